//! Finding the Python packages the embedded interpreter must see.

use std::path::{Path, PathBuf};

/// The `site-packages` folder of the project's virtual environment: `PRAXIS_VENV`, else `VIRTUAL_ENV`, else
/// `.venv` in the current directory or the workspace that built praxis. `None` when none exists.
pub fn site_packages() -> Option<PathBuf> {
    let candidates = [
        std::env::var_os("PRAXIS_VENV").map(PathBuf::from),
        std::env::var_os("VIRTUAL_ENV").map(PathBuf::from),
        Some(PathBuf::from(".venv")),
        Some(workspace_root().join(".venv")),
    ];
    candidates.into_iter().flatten().find_map(|venv| site_packages_in(&venv))
}

fn site_packages_in(venv: &Path) -> Option<PathBuf> {
    let lib = venv.join("lib");
    let mut entries: Vec<PathBuf> = std::fs::read_dir(&lib)
        .ok()?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().is_some_and(|n| n.to_string_lossy().starts_with("python")))
        .map(|p| p.join("site-packages"))
        .filter(|p| p.is_dir())
        .collect();
    entries.sort(); // one venv has one python*, but keep the choice deterministic
    entries.into_iter().next().map(|p| p.canonicalize().unwrap_or(p))
}

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// The folder holding the bundled `praxis_sims` package: `PRAXIS_PYTHON_DIR`, else `python-bridge/python` of the
/// workspace that built praxis.
pub fn bundled_python_dir() -> PathBuf {
    std::env::var_os("PRAXIS_PYTHON_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| Path::new(env!("CARGO_MANIFEST_DIR")).join("python"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_venv_layout_yields_its_site_packages() {
        let dir = tempfile::tempdir().unwrap();
        let site = dir.path().join("lib/python3.11/site-packages");
        std::fs::create_dir_all(&site).unwrap();
        assert_eq!(site_packages_in(dir.path()), Some(site.canonicalize().unwrap()));
        assert_eq!(site_packages_in(&dir.path().join("missing")), None);
    }

    #[test]
    fn the_bundled_package_is_where_the_crate_keeps_it() {
        if std::env::var_os("PRAXIS_PYTHON_DIR").is_none() {
            assert!(bundled_python_dir().join("praxis_sims/__init__.py").is_file());
        }
    }
}
