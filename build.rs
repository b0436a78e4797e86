//! Records the git revision of the checkout so run manifests can name exactly what produced them; with the
//! `python` feature, links the binaries with an rpath to the libpython pyo3 was configured against (otherwise the
//! loader finds Debian's system libpython, which does not see the packages of the configured interpreter).
fn main() {
    println!("cargo:rerun-if-changed=.git/HEAD");
    println!("cargo:rerun-if-changed=.git/refs/heads");
    let rev = std::process::Command::new("git")
        .args(["rev-parse", "--short=12", "HEAD"])
        .output()
        .ok()
        .filter(|o| o.status.success())
        .and_then(|o| String::from_utf8(o.stdout).ok())
        .map(|s| s.trim().to_string())
        .unwrap_or_default();
    println!("cargo:rustc-env=PRAXIS_GIT_REVISION={rev}");
    if let Ok(dir) = std::env::var("DEP_PRAXIS_PYTHON_LIBDIR") {
        println!("cargo:rustc-link-arg=-Wl,-rpath,{dir}");
    }
}
