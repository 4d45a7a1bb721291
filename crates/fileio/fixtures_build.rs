//! The build script of every crate with fixture tests: `cfg(fixtures)` when `OHGESTURE_FIXTURES` is
//! set, so that those tests are marked `#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]`
//! and a plain `cargo test` reports them as ignored, counted, instead of passing without running.
//! Likewise `cfg(gltf_validator)` when `GLTF_VALIDATOR` names a folder with the npm package
//! `gltf-validator` installed (`.ci/run` installs it where node and npm exist).
fn main() {
    for (var, cfg) in [("OHGESTURE_FIXTURES", "fixtures"), ("GLTF_VALIDATOR", "gltf_validator")] {
        println!("cargo::rerun-if-env-changed={var}");
        println!("cargo::rustc-check-cfg=cfg({cfg})");
        if std::env::var_os(var).is_some() {
            println!("cargo::rustc-cfg={cfg}");
        }
    }
}
