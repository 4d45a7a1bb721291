//! The build script of every crate with fixture tests: `cfg(fixtures)` when `OHGESTURE_FIXTURES` is
//! set, so that those tests are marked `#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]`
//! and a plain `cargo test` reports them as ignored, counted, instead of passing without running.
fn main() {
    println!("cargo::rerun-if-env-changed=OHGESTURE_FIXTURES");
    println!("cargo::rustc-check-cfg=cfg(fixtures)");
    if std::env::var_os("OHGESTURE_FIXTURES").is_some() {
        println!("cargo::rustc-cfg=fixtures");
    }
}
