//! `ohgesture retarget`: motion of one humanoid skeleton onto another (crate `rig`).

use super::export::{self, Units};
use anyhow::{bail, Context};
use clap::Args;
use motion::{Bvh, ReadOptions};
use rig::RigMap;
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
  ohgesture retarget generated.bvh --to rig.bvh --map rig_map.toml -o on_rig.glb"
)]
pub struct RetargetArgs {
    /// The motion to carry over (BVH).
    input: PathBuf,
    /// A BVH of the target skeleton (its motion is ignored).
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
    if args.to.extension().is_some_and(|e| e.eq_ignore_ascii_case("glb")) {
        bail!("{}: a .glb target is not read yet; give a BVH of the target skeleton", args.to.display());
    }
    let source = Bvh::read(&args.input, ReadOptions::default())?;
    let target = Bvh::read(&args.to, ReadOptions::default())?.skeleton;
    let map = |path: &Option<PathBuf>, skeleton: &motion::Skeleton, file: &Path| -> anyhow::Result<RigMap> {
        match path {
            Some(path) => Ok(RigMap::read(path, skeleton)?),
            None => RigMap::detect(skeleton).with_context(|| file.display().to_string()),
        }
    };
    let source_map = map(&args.source_map, &source.skeleton, &args.input)?;
    let target_map = map(&args.map, &target, &args.to)?;
    let (bvh, report) = rig::retarget(&source, &source_map, &target, &target_map)?;
    if export::is_glb(&args.output) {
        export::write(
            &bvh,
            &rig::GlbOptions { unit_m: args.units.metres(), ..Default::default() },
            &args.output,
        )?;
    } else {
        bvh.write(&args.output).with_context(|| format!("writing {}", args.output.display()))?;
    }
    if !report.unmatched.is_empty() {
        tracing::warn!(
            "{} target joints got no source and keep their rest pose: {}",
            report.unmatched.len(),
            report.unmatched.join(", ")
        );
    }
    if args.json {
        let bones: Vec<_> = report
            .bones
            .iter()
            .map(|(b, s, t)| serde_json::json!({"bone": b, "source": s, "target": t}))
            .collect();
        let summary = serde_json::json!({
            "output": args.output, "source_rig": source_map.source, "target_rig": target_map.source,
            "bones": bones, "unmatched": report.unmatched, "scale": report.scale, "frames": bvh.frames(),
        });
        println!("{}", serde_json::to_string_pretty(&summary)?);
    }
    Ok(())
}
