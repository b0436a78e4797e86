//! Links this crate's own test binaries with an rpath to the libpython pyo3 was configured against (without it the
//! loader picks Debian's system libpython, which does not see the configured interpreter's packages), and passes
//! that directory on (`links`) so the `praxis` binary's build script can add the same rpath.

fn main() {
    pyo3_build_config::add_libpython_rpath_link_args();
    if let Some(dir) = pyo3_build_config::get().lib_dir() {
        println!("cargo:libdir={dir}");
    }
}
