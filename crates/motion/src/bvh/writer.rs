//! The canonical BVH writer: tabs, one item per line, six decimals for offsets and motion values (as
//! ZEGGS `bvh.save` and most exporters write), End Sites kept, `Frame Time:` in shortest round-trip form.
//! Blender, Unity and Unreal importers read this layout.
//!
//! Joints are written depth-first. A skeleton in another parent-before-child order is written
//! depth-first with its motion columns permuted to match, so the file stays consistent; a parent index
//! that is not smaller than its child's makes that joint a root.

use super::Bvh;
use crate::skeleton::Skeleton;
use glam::DVec3;
use std::fmt::{self, Write};

impl fmt::Display for Bvh {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let order = depth_first(&self.skeleton);
        let mut out = Writer { f, buf: String::with_capacity(32) };
        out.hierarchy(&self.skeleton, &order)?;
        out.motion(self, &order)
    }
}

fn valid_parent(skeleton: &Skeleton, j: usize) -> Option<usize> {
    skeleton.joints[j].parent.filter(|&p| p < j)
}

/// Joint indices in depth-first order (children in index order).
fn depth_first(skeleton: &Skeleton) -> Vec<usize> {
    let n = skeleton.joints.len();
    let mut children = vec![Vec::new(); n];
    let mut stack = Vec::new();
    for j in (0..n).rev() {
        match valid_parent(skeleton, j) {
            Some(p) => children[p].push(j),
            None => stack.push(j),
        }
    }
    let mut order = Vec::with_capacity(n);
    while let Some(j) = stack.pop() {
        order.push(j);
        stack.extend(&children[j]);
    }
    order
}

struct Writer<'a, 'b> {
    f: &'a mut fmt::Formatter<'b>,
    buf: String,
}

impl Writer<'_, '_> {
    /// Writes `v` with six decimals, never as `-0.000000`.
    fn number(&mut self, v: f64) -> fmt::Result {
        self.buf.clear();
        write!(self.buf, "{v:.6}")?;
        let text = self.buf.strip_prefix('-').filter(|t| t.bytes().all(|b| b == b'0' || b == b'.'));
        self.f.write_str(text.unwrap_or(&self.buf))
    }

    fn indent(&mut self, depth: usize) -> fmt::Result {
        (0..depth).try_for_each(|_| self.f.write_char('\t'))
    }

    fn offset(&mut self, depth: usize, v: DVec3) -> fmt::Result {
        self.indent(depth)?;
        self.f.write_str("OFFSET")?;
        for k in 0..3 {
            self.f.write_char(' ')?;
            self.number(v[k])?;
        }
        self.f.write_char('\n')
    }

    fn hierarchy(&mut self, skeleton: &Skeleton, order: &[usize]) -> fmt::Result {
        self.f.write_str("HIERARCHY\n")?;
        let mut open: Vec<usize> = Vec::new();
        for &j in order {
            let parent = valid_parent(skeleton, j);
            while open.last().copied() != parent {
                // A depth-first order always has the parent open, so this never runs dry.
                let Some(done) = open.pop() else { break };
                self.close(skeleton, done, open.len())?;
            }
            let joint = &skeleton.joints[j];
            let depth = open.len();
            self.indent(depth)?;
            let keyword = if parent.is_some() { "JOINT" } else { "ROOT" };
            writeln!(self.f, "{keyword} {}", joint.name)?;
            self.indent(depth)?;
            self.f.write_str("{\n")?;
            self.offset(depth + 1, joint.offset)?;
            if !joint.channels.is_empty() {
                self.indent(depth + 1)?;
                write!(self.f, "CHANNELS {}", joint.channels.len())?;
                for c in &joint.channels {
                    write!(self.f, " {c}")?;
                }
                self.f.write_char('\n')?;
            }
            open.push(j);
        }
        while let Some(done) = open.pop() {
            self.close(skeleton, done, open.len())?;
        }
        Ok(())
    }

    /// Ends joint `j` (at `depth`): its End Site, if any, then `}`.
    fn close(&mut self, skeleton: &Skeleton, j: usize, depth: usize) -> fmt::Result {
        if let Some(site) = skeleton.joints[j].end_site {
            self.indent(depth + 1)?;
            self.f.write_str("End Site\n")?;
            self.indent(depth + 1)?;
            self.f.write_str("{\n")?;
            self.offset(depth + 2, site)?;
            self.indent(depth + 1)?;
            self.f.write_str("}\n")?;
        }
        self.indent(depth)?;
        self.f.write_str("}\n")
    }

    fn motion(&mut self, bvh: &Bvh, order: &[usize]) -> fmt::Result {
        let frames = bvh.frames();
        writeln!(self.f, "MOTION\nFrames: {frames}\nFrame Time: {}", bvh.frame_time_s)?;
        let starts = bvh.skeleton.channel_starts();
        for frame in 0..frames {
            let row = bvh.frame(frame);
            let mut first = true;
            for &j in order {
                let start = starts[j];
                for &v in &row[start..start + bvh.skeleton.joints[j].channels.len()] {
                    if !first {
                        self.f.write_char(' ')?;
                    }
                    first = false;
                    self.number(v)?;
                }
            }
            self.f.write_char('\n')?;
        }
        Ok(())
    }
}
