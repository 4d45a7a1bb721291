//! The Khronos glTF validator (npm `gltf-validator`, under `GLTF_VALIDATOR`) finds no error and no
//! warning in what we write: a motion with and without the mannequin, and a character we animated.

mod common;

use rig::{Character, GlbOptions, MeshKind, RigMap};
use std::path::Path;
use std::process::Command;

/// The validator's (errors, warnings, first messages) for the `.glb` at `path`.
fn validate(path: &Path) -> (u64, u64, String) {
    let script = "const v = require('gltf-validator'); const fs = require('fs');\
        v.validateBytes(new Uint8Array(fs.readFileSync(process.argv[1]))).then((r) => console.log(JSON.stringify({\
        errors: r.issues.numErrors, warnings: r.issues.numWarnings, messages: r.issues.messages.slice(0, 5) })));";
    let modules = Path::new(&std::env::var("GLTF_VALIDATOR").unwrap()).join("node_modules");
    let run = Command::new("node")
        .env("NODE_PATH", modules)
        .args(["-e", script])
        .arg(path)
        .output()
        .expect("running node");
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    (report["errors"].as_u64().unwrap(), report["warnings"].as_u64().unwrap(), report["messages"].to_string())
}

#[test]
#[cfg_attr(not(gltf_validator), ignore = "needs GLTF_VALIDATOR (a folder with npm gltf-validator)")]
fn the_validator_accepts_every_file_we_write() {
    let dir = tempfile::tempdir().unwrap();
    let source = common::source();
    let with_mesh = rig::to_glb(&source, &GlbOptions::default()).unwrap();
    let bare = rig::to_glb(&source, &GlbOptions { mesh: MeshKind::None, ..GlbOptions::default() }).unwrap();
    let target = motion::Bvh::from_local_pose(
        &common::target(),
        &motion::pose::LocalPose {
            joints: 14,
            frames: 1,
            rot: vec![glam::DQuat::IDENTITY; 14],
            pos: common::target().joints.iter().map(|j| j.offset).collect(),
        },
        0.1,
    )
    .unwrap();
    let character =
        Character::parse(&rig::to_glb(&target, &GlbOptions::default()).unwrap(), "character").unwrap();
    let maps = (RigMap::detect(&source.skeleton).unwrap(), RigMap::detect(character.skeleton()).unwrap());
    let (animated, _) = character.animate(&source, &maps.0, &maps.1).unwrap();
    for (name, bytes) in [("mannequin.glb", with_mesh), ("bare.glb", bare), ("animated.glb", animated)] {
        let path = dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        let (errors, warnings, messages) = validate(&path);
        println!("{name}: {errors} errors, {warnings} warnings {messages}");
        assert_eq!((errors, warnings), (0, 0), "{name}: {messages}");
    }
}
