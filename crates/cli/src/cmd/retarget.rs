//! `ohgesture retarget`: motion of one humanoid skeleton onto another (crate `rig`).

use super::export::{self, Units};
use anyhow::{bail, Context};
use clap::Args;
use motion::{Bvh, ReadOptions};
use rig::{Character, RigMap};
use std::path::{Path, PathBuf};

/// The options of `ohgesture retarget` (its description is the `after_help` text).
#[derive(Args)]
#[command(
    after_help = "Carries the motion of IN onto the skeleton of --to: every humanoid bone both rigs have points
where the source's bone points, whatever the names, proportions, rest poses (T or A) and joint counts;
the hips move as the source's, scaled by the legs' length ratio. Joints are named by the built-in rigs
(ZeroEGGS, Mixamo, CMU, the Unreal mannequin, SMPL-X, VRM), found by their names, or by a map: a TOML
file of humanoid bone = \"joint\" lines (VRM's bone names: hips, spine, chest, upperChest, neck, head,
leftShoulder, leftUpperArm, leftLowerArm, leftHand, leftThumbProximal, …, leftUpperLeg, leftLowerLeg,
leftFoot, leftToes). Target joints that get no source keep their rest rotation and are listed.

Examples:
  ohgesture retarget generated.bvh --to mixamo_character.bvh -o on_mixamo.bvh
  ohgesture retarget generated.bvh --to my_avatar.glb -o my_avatar_talking.glb
  ohgesture retarget generated.bvh --to rig.bvh --map rig_map.toml -o on_rig.glb"
)]
pub struct RetargetArgs {
    /// The motion to carry over (BVH).
    input: PathBuf,
    /// The target: a BVH of its skeleton (its motion is ignored), or a character (.glb with a
    /// skinned humanoid), which is written back with the motion as its first animation.
    #[arg(long)]
    to: PathBuf,
    /// The target's humanoid bones (default: found by the built-in rigs' names).
    #[arg(long)]
    map: Option<PathBuf>,
    /// The source's humanoid bones (default: found by the built-in rigs' names).
    #[arg(long)]
    source_map: Option<PathBuf>,
    /// Where to write the result: .bvh, or .glb for binary glTF with a mannequin.
    #[arg(short, long)]
    output: PathBuf,
    /// The target's length unit, for a .glb output.
    #[arg(long, value_enum, default_value_t = Units::Cm)]
    units: Units,
    /// Print what was mapped as JSON on stdout.
    #[arg(long)]
    json: bool,
}

pub fn run(args: RetargetArgs) -> anyhow::Result<()> {
    let source = Bvh::read(&args.input, ReadOptions::default())?;
    let source_map = rig_map(&args.source_map, &source.skeleton, &args.input)?;
    let (frames, target_map, report) = if export::is_glb(&args.to) {
        onto_character(&args, &source, &source_map)?
    } else {
        onto_skeleton(&args, &source, &source_map)?
    };
    if !report.unmatched.is_empty() {
        let (n, names) = (report.unmatched.len(), report.unmatched.join(", "));
        tracing::warn!("{n} target joints got no source and keep their rest pose: {names}");
    }
    if args.json {
        let bones: Vec<_> = report
            .bones
            .iter()
            .map(|(b, s, t)| serde_json::json!({"bone": b, "source": s, "target": t}))
            .collect();
        let summary = serde_json::json!({
            "output": args.output, "source_rig": source_map.source, "target_rig": target_map.source,
            "bones": bones, "unmatched": report.unmatched, "scale": report.scale, "frames": frames,
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}

/// The humanoid bones of `skeleton` (read from `file`): from a map file, or found by their names.
fn rig_map(map: &Option<PathBuf>, skeleton: &motion::Skeleton, file: &Path) -> anyhow::Result<RigMap> {
    match map {
        Some(path) => Ok(RigMap::read(path, skeleton)?),
        None => RigMap::detect(skeleton).with_context(|| file.display().to_string()),
    }
}

/// Onto the skeleton of a BVH, written as BVH or as glTF with the mannequin.
fn onto_skeleton(
    args: &RetargetArgs,
    source: &Bvh,
    source_map: &RigMap,
) -> anyhow::Result<(usize, RigMap, rig::Report)> {
    let target = Bvh::read(&args.to, ReadOptions::default())?.skeleton;
    let target_map = rig_map(&args.map, &target, &args.to)?;
    let (bvh, report) = rig::retarget(source, source_map, &target, &target_map)?;
    if export::is_glb(&args.output) {
        let options = rig::GlbOptions { unit_m: args.units.metres(), ..Default::default() };
        export::write(&bvh, &options, &args.output)?;
    } else {
        bvh.write(&args.output).with_context(|| format!("writing {}", args.output.display()))?;
    }
    Ok((bvh.frames(), target_map, report))
}

/// Onto a character (.glb): the character's file with the motion as its first animation.
fn onto_character(
    args: &RetargetArgs,
    source: &Bvh,
    source_map: &RigMap,
) -> anyhow::Result<(usize, RigMap, rig::Report)> {
    if !export::is_glb(&args.output) {
        bail!("{}: a character (.glb) is written as .glb; name the output so", args.output.display());
    }
    let character = Character::read(&args.to)?;
    let target_map = rig_map(&args.map, character.skeleton(), &args.to)?;
    let (bytes, report) = character.animate(source, source_map, &target_map)?;
    fileio::write_atomic(&args.output, &bytes)?;
    Ok((source.frames(), target_map, report))
}
