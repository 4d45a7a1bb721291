//! BVH text exactly as ZEGGS `anim/bvh.py::save` writes it, for byte-level comparison with the peers'
//! files: `%f` numbers (so `-0.000000` stays), a space after the last channel of 6-channel lines,
//! `Frame Time: %f`, and a space after every motion value. The project's canonical writer is
//! [`Bvh::write`]; this one exists only to reproduce the peers' output.

use crate::{Bvh, BvhError};
use std::fmt::Write;
use std::path::Path;

/// The peers' text of `bvh`. Joints are written depth-first, children in index order (as `save_joint`
/// does); motion columns follow the same order.
pub fn to_peer_text(bvh: &Bvh) -> String {
    let skeleton = &bvh.skeleton;
    let n = skeleton.joints.len();
    let mut out = String::from("HIERARCHY\n");
    let mut order = Vec::with_capacity(n);
    for root in (0..n).filter(|&j| skeleton.joints[j].parent.is_none_or(|p| p >= j)) {
        write_joint(bvh, root, 0, &mut out, &mut order);
    }
    let frames = bvh.frames();
    let _ = write!(out, "MOTION\nFrames: {frames}\nFrame Time: {:.6}\n", bvh.frame_time_s);
    let starts = skeleton.channel_starts();
    for t in 0..frames {
        let row = bvh.frame(t);
        for &j in &order {
            for v in &row[starts[j]..starts[j] + skeleton.joints[j].channels.len()] {
                let _ = write!(out, "{v:.6} ");
            }
        }
        out.push('\n');
    }
    out
}

fn write_joint(bvh: &Bvh, j: usize, depth: usize, out: &mut String, order: &mut Vec<usize>) {
    let joint = &bvh.skeleton.joints[j];
    let tabs = |d: usize| "\t".repeat(d);
    order.push(j);
    let keyword = if depth == 0 { "ROOT" } else { "JOINT" };
    let o = joint.offset;
    let _ = write!(out, "{t}{keyword} {}\n{t}{{\n", joint.name, t = tabs(depth));
    let _ = writeln!(out, "{}OFFSET {:.6} {:.6} {:.6}", tabs(depth + 1), o.x, o.y, o.z);
    let names: Vec<&str> = joint.channels.iter().map(|c| c.name()).collect();
    let trailing = if names.len() == 6 { " " } else { "" };
    let _ = writeln!(out, "{}CHANNELS {} {}{trailing}", tabs(depth + 1), names.len(), names.join(" "));
    let children: Vec<usize> =
        (j + 1..bvh.skeleton.joints.len()).filter(|&c| bvh.skeleton.joints[c].parent == Some(j)).collect();
    for &c in &children {
        write_joint(bvh, c, depth + 1, out, order);
    }
    if let Some(site) = joint.end_site.filter(|_| children.is_empty()) {
        let (t1, t2) = (tabs(depth + 1), tabs(depth + 2));
        let _ = write!(
            out,
            "{t1}End Site\n{t1}{{\n{t2}OFFSET {:.6} {:.6} {:.6}\n{t1}}}\n",
            site.x, site.y, site.z
        );
    }
    let _ = writeln!(out, "{}}}", tabs(depth));
}

/// Writes [`to_peer_text`] atomically, after the same checks as [`Bvh::write`] (finite values, whole
/// frames, positive frame time).
pub fn write_peer_text(bvh: &Bvh, path: &Path) -> Result<(), BvhError> {
    let columns = bvh.skeleton.channel_count();
    if !(bvh.frame_time_s.is_finite() && bvh.frame_time_s > 0.0) || bvh.values.len() != bvh.frames() * columns
    {
        return Err(BvhError::Invalid(format!(
            "{} values, frame time {} s",
            bvh.values.len(),
            bvh.frame_time_s
        )));
    }
    if let Some(i) = bvh.values.iter().position(|v| !v.is_finite()) {
        return Err(BvhError::Invalid(format!(
            "value {} of frame {} is {}",
            i % columns + 1,
            i / columns,
            bvh.values[i]
        )));
    }
    fileio::write_atomic(path, to_peer_text(bvh).as_bytes())?;
    Ok(())
}
