//! `ohgesture export`: a BVH as binary glTF (crate `rig`), for tools that import no BVH.

use anyhow::Context;
use clap::{Args, ValueEnum};
use std::path::{Path, PathBuf};

/// The options of `ohgesture export` (its description is the `after_help` text).
#[derive(Args)]
#[command(
    after_help = "Writes a binary glTF 2.0 file: every joint a node (metres, Y-up), one animation at the
motion's frame rate (a rotation per joint every frame, translations where the BVH has positions), and a
procedural mannequin mesh skinned to the skeleton, so that Unity (glTFast), Unreal, Blender, three.js
and any glTF viewer show a character. `generate -o take.glb` writes the same file.

Examples:
  ohgesture export take.bvh -o take.glb
  ohgesture export cmu.bvh -o cmu.glb --units in --mesh none"
)]
pub struct ExportArgs {
    /// The BVH file to export.
    input: PathBuf,
    /// The .glb file to write (atomically).
    #[arg(short, long)]
    output: PathBuf,
    /// The mesh: a mannequin skinned to the skeleton, or none (nodes and animation only).
    #[arg(long, value_enum, default_value_t = Mesh::Mannequin)]
    mesh: Mesh,
    /// The BVH's length unit (ZeroEGGS, Mixamo and most capture write centimetres).
    #[arg(long, value_enum, default_value_t = Units::Cm)]
    units: Units,
    /// Print a JSON summary on stdout.
    #[arg(long)]
    json: bool,
}

#[derive(Clone, Copy, ValueEnum)]
enum Mesh {
    Mannequin,
    None,
}

/// Length units of a BVH.
#[derive(Clone, Copy, ValueEnum)]
pub enum Units {
    Cm,
    M,
    Mm,
    In,
}

impl Units {
    pub fn metres(self) -> f64 {
        match self {
            Units::Cm => 0.01,
            Units::M => 1.0,
            Units::Mm => 0.001,
            Units::In => 0.0254,
        }
    }
}

pub fn run(args: ExportArgs) -> anyhow::Result<()> {
    let bvh = motion::Bvh::read(&args.input, motion::ReadOptions::default())?;
    let mesh = match args.mesh {
        Mesh::Mannequin => rig::MeshKind::Mannequin,
        Mesh::None => rig::MeshKind::None,
    };
    let options = rig::GlbOptions { unit_m: args.units.metres(), mesh };
    write(&bvh, &options, &args.output)?;
    if args.json {
        let summary = serde_json::json!({
            "output": args.output, "joints": bvh.skeleton.joints.len(), "frames": bvh.frames(), "fps": bvh.fps(),
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}

/// Writes `bvh` as `.glb` to `path`, naming the file in an error.
pub fn write(bvh: &motion::Bvh, options: &rig::GlbOptions, path: &Path) -> anyhow::Result<()> {
    rig::write_glb(bvh, options, path).with_context(|| format!("exporting {}", path.display()))
}

/// Whether `path` asks for glTF by its extension.
pub fn is_glb(path: &Path) -> bool {
    path.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb"))
}
