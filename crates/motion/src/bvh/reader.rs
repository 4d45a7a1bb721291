//! The BVH reader: one pass over the bytes, no allocation per number, explicit stacks (no recursion)
//! so any hierarchy depth is fine.
//!
//! Keywords are matched case-insensitively. Joint names are the rest of the `ROOT`/`JOINT` line (they
//! may hold colons or spaces); a `{` at the end of that line opens the block. A joint needs an OFFSET;
//! CHANNELS are optional (none means no values on the motion lines).

use super::cursor::{fields, Cursor};
use super::error::{BvhError, SyntaxError};
use super::{Bvh, ReadOptions};
use crate::skeleton::{Channel, Joint, Skeleton};
use glam::DVec3;
use std::collections::HashMap;
use std::path::Path;

/// An open `{ ... }` block of the hierarchy.
enum Block {
    Joint { index: usize, line: usize, has_offset: bool, has_channels: bool },
    Site { owner: usize, line: usize, offset: Option<DVec3> },
}

struct Reader<'a> {
    cursor: Cursor<'a>,
    path: &'a Path,
}

type Result<T> = std::result::Result<T, BvhError>;

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

fn is(token: &[u8], keyword: &str) -> bool {
    token.eq_ignore_ascii_case(keyword.as_bytes())
}

/// Parses one number; `field` (built only on error) names it in the message.
fn number(token: &[u8], field: impl FnOnce() -> String) -> std::result::Result<f64, SyntaxError> {
    let parsed = std::str::from_utf8(token).ok().and_then(|s| s.parse::<f64>().ok());
    match parsed {
        Some(v) if v.is_finite() => Ok(v),
        Some(_) => Err(SyntaxError::NotFinite { field: field(), text: text(token) }),
        None => Err(SyntaxError::NotANumber { field: field(), text: text(token) }),
    }
}

pub(crate) fn parse(bytes: &[u8], path: &Path, opts: ReadOptions) -> Result<Bvh> {
    let mut reader = Reader { cursor: Cursor::new(bytes), path };
    let skeleton = reader.hierarchy()?;
    let (frame_count, frames_line) = reader.frames_header()?;
    let frame_time_s = reader.frame_time()?;
    let values = reader.motion(&skeleton, frame_count, frames_line, opts)?;
    Ok(Bvh { skeleton, frame_time_s, values })
}

impl<'a> Reader<'a> {
    fn err(&self, line: usize, kind: SyntaxError) -> BvhError {
        BvhError::Syntax { path: self.path.to_path_buf(), line, kind }
    }

    /// The next token, or an end-of-file error saying what was expected.
    fn token(&mut self, expected: &'static str) -> Result<(&'a [u8], usize)> {
        match self.cursor.token() {
            Some(t) => Ok(t),
            None => Err(self.err(self.cursor.line(), SyntaxError::UnexpectedEof { expected })),
        }
    }

    fn expect(&mut self, keyword: &'static str) -> Result<usize> {
        let (tok, line) = self.token(keyword)?;
        if is(tok, keyword) {
            Ok(line)
        } else {
            Err(self.err(line, SyntaxError::Expected { expected: keyword, found: text(tok) }))
        }
    }

    fn hierarchy(&mut self) -> Result<Skeleton> {
        if self.cursor.at_end() {
            return Err(self.err(self.cursor.line(), SyntaxError::Empty));
        }
        self.expect("HIERARCHY")?;
        let mut joints: Vec<Joint> = Vec::new();
        let mut first_line: HashMap<String, usize> = HashMap::new();
        let mut stack: Vec<Block> = Vec::new();
        loop {
            let Some((tok, line)) = self.cursor.token() else {
                return Err(self.eof_in_hierarchy(&stack, &joints));
            };
            let top = stack.last_mut();
            match top {
                _ if is(tok, "MOTION") => {
                    if let Some(open) = stack.last() {
                        return Err(self.unclosed(open, &joints, line, "MOTION"));
                    }
                    if joints.is_empty() {
                        return Err(
                            self.err(line, SyntaxError::Expected { expected: "ROOT", found: text(tok) })
                        );
                    }
                    return Ok(Skeleton { joints });
                }
                _ if tok == b"}" => {
                    let Some(open) = stack.pop() else {
                        let detail = "'}' with no open '{'".to_string();
                        return Err(self.err(line, SyntaxError::Unbalanced { detail }));
                    };
                    self.close(open, &mut joints)?;
                }
                None if is(tok, "ROOT") => {
                    let index = self.open_joint(None, &mut joints, &mut first_line, line)?;
                    stack.push(Block::Joint { index, line, has_offset: false, has_channels: false });
                }
                Some(Block::Joint { index, .. }) if is(tok, "JOINT") => {
                    let parent = *index;
                    let index = self.open_joint(Some(parent), &mut joints, &mut first_line, line)?;
                    stack.push(Block::Joint { index, line, has_offset: false, has_channels: false });
                }
                Some(Block::Joint { index, .. }) if is(tok, "End") => {
                    let owner = *index;
                    self.open_end_site(&joints[owner], line)?;
                    stack.push(Block::Site { owner, line, offset: None });
                }
                Some(Block::Joint { index, has_offset, .. }) if is(tok, "OFFSET") => {
                    let owner = joint_owner(&joints[*index]);
                    if std::mem::replace(has_offset, true) {
                        return Err(self.err(line, SyntaxError::Repeated { what: "OFFSET", owner }));
                    }
                    joints[*index].offset = self.offset(&owner)?;
                }
                Some(Block::Site { owner, offset, .. }) if is(tok, "OFFSET") => {
                    let owner = site_owner(&joints[*owner]);
                    if offset.is_some() {
                        return Err(self.err(line, SyntaxError::Repeated { what: "OFFSET", owner }));
                    }
                    *offset = Some(self.offset(&owner)?);
                }
                Some(Block::Joint { index, has_channels, .. }) if is(tok, "CHANNELS") => {
                    if std::mem::replace(has_channels, true) {
                        let owner = joint_owner(&joints[*index]);
                        return Err(self.err(line, SyntaxError::Repeated { what: "CHANNELS", owner }));
                    }
                    joints[*index].channels = self.channels(&joints[*index].name)?;
                }
                _ => {
                    let expected = match stack.last() {
                        None => "ROOT or MOTION",
                        Some(Block::Joint { .. }) => "OFFSET, CHANNELS, JOINT, End Site or '}'",
                        Some(Block::Site { .. }) => "OFFSET or '}' inside an End Site",
                    };
                    return Err(self.err(line, SyntaxError::Expected { expected, found: text(tok) }));
                }
            }
        }
    }

    fn eof_in_hierarchy(&self, stack: &[Block], joints: &[Joint]) -> BvhError {
        let line = self.cursor.line();
        match stack.last() {
            Some(open) => self.unclosed(open, joints, line, "the end of the file"),
            None if joints.is_empty() => self.err(line, SyntaxError::UnexpectedEof { expected: "ROOT" }),
            None => self.err(line, SyntaxError::UnexpectedEof { expected: "MOTION" }),
        }
    }

    fn unclosed(&self, open: &Block, joints: &[Joint], line: usize, what: &str) -> BvhError {
        let (name, opened) = match open {
            Block::Joint { index, line, .. } => (joint_owner(&joints[*index]), *line),
            Block::Site { owner, line, .. } => (site_owner(&joints[*owner]), *line),
        };
        let detail = format!("{what} comes inside {name} (opened on line {opened}): a '}}' is missing");
        self.err(line, SyntaxError::Unbalanced { detail })
    }

    /// Checks what a closed block must have and files an End Site with its owner.
    fn close(&self, open: Block, joints: &mut [Joint]) -> Result<()> {
        match open {
            Block::Joint { index, line, has_offset: false, .. } => {
                Err(self.err(line, SyntaxError::MissingOffset { owner: joint_owner(&joints[index]) }))
            }
            Block::Joint { .. } => Ok(()),
            Block::Site { owner, line, offset } => {
                let Some(offset) = offset else {
                    let owner = site_owner(&joints[owner]);
                    return Err(self.err(line, SyntaxError::MissingOffset { owner }));
                };
                joints[owner].end_site = Some(offset);
                Ok(())
            }
        }
    }

    /// Reads a joint's name (rest of the line) and its `{`, checks the name is new, adds the joint.
    fn open_joint(
        &mut self,
        parent: Option<usize>,
        joints: &mut Vec<Joint>,
        first_line: &mut HashMap<String, usize>,
        line: usize,
    ) -> Result<usize> {
        let (rest, _) = self.cursor.rest_of_line();
        let (name, brace) = match rest.strip_suffix(b"{") {
            Some(before) => (before.trim_ascii(), true),
            None => (rest, false),
        };
        if name.is_empty() || name.ends_with(b"{") {
            let expected = "a joint name after ROOT/JOINT";
            return Err(self.err(line, SyntaxError::Expected { expected, found: text(rest) }));
        }
        let name = text(name);
        if let Some(&first) = first_line.get(&name) {
            return Err(self.err(line, SyntaxError::DuplicateJoint { name, first_line: first }));
        }
        if !brace {
            self.expect("{")?;
        }
        first_line.insert(name.clone(), line);
        joints.push(Joint { name, parent, offset: DVec3::ZERO, channels: Vec::new(), end_site: None });
        Ok(joints.len() - 1)
    }

    /// After `End`: the word `Site` and the `{`.
    fn open_end_site(&mut self, owner: &Joint, line: usize) -> Result<()> {
        if owner.end_site.is_some() {
            let owner = joint_owner(owner);
            return Err(self.err(line, SyntaxError::Repeated { what: "End Site", owner }));
        }
        let (rest, _) = self.cursor.rest_of_line();
        let (site, brace) = match rest.strip_suffix(b"{") {
            Some(before) => (before.trim_ascii(), true),
            None => (rest, false),
        };
        if !is(site, "Site") {
            let found = format!("End {}", text(rest));
            return Err(self.err(line, SyntaxError::Expected { expected: "End Site", found }));
        }
        if !brace {
            self.expect("{")?;
        }
        Ok(())
    }

    /// Three OFFSET numbers; `owner` names the joint or End Site in messages.
    fn offset(&mut self, owner: &str) -> Result<DVec3> {
        let mut v = DVec3::ZERO;
        for (axis, name) in ["x", "y", "z"].into_iter().enumerate() {
            let (tok, line) = self.token("an OFFSET value")?;
            v[axis] = number(tok, || format!("OFFSET {name} of {owner}")).map_err(|k| self.err(line, k))?;
        }
        Ok(v)
    }

    fn channels(&mut self, joint: &str) -> Result<Vec<Channel>> {
        let (tok, line) = self.token("the CHANNELS count")?;
        let count = std::str::from_utf8(tok).ok().and_then(|s| s.parse::<usize>().ok());
        let count = match count {
            Some(n) if n <= 6 => n,
            _ => {
                let field = format!("CHANNELS count of joint '{joint}'");
                let message = format!("expected a whole number from 0 to 6, found '{}'", text(tok));
                return Err(self.err(line, SyntaxError::BadValue { field, message }));
            }
        };
        let mut channels = Vec::with_capacity(count);
        for _ in 0..count {
            let (tok, line) = self.token("a channel name")?;
            let channel = std::str::from_utf8(tok).ok().and_then(Channel::from_name);
            let Some(channel) = channel else {
                return Err(self.err(line, SyntaxError::UnknownChannel { name: text(tok) }));
            };
            if channels.contains(&channel) {
                let kind = SyntaxError::DuplicateChannel { channel: channel.name(), joint: joint.into() };
                return Err(self.err(line, kind));
            }
            channels.push(channel);
        }
        Ok(channels)
    }

    /// `Frames: N`; returns N and its line.
    fn frames_header(&mut self) -> Result<(usize, usize)> {
        self.expect("Frames:")?;
        let (tok, line) = self.token("the frame count")?;
        match std::str::from_utf8(tok).ok().and_then(|s| s.parse::<usize>().ok()) {
            Some(n) => Ok((n, line)),
            None => {
                let message = format!("expected a whole number of frames, found '{}'", text(tok));
                Err(self.err(line, SyntaxError::BadValue { field: "Frames".into(), message }))
            }
        }
    }

    /// `Frame Time: t` (seconds, positive); the rest of that line must be empty.
    fn frame_time(&mut self) -> Result<f64> {
        self.expect("Frame")?;
        self.expect("Time:")?;
        let (tok, line) = self.token("the frame time")?;
        let t = number(tok, || "Frame Time".into()).map_err(|k| self.err(line, k))?;
        if t <= 0.0 {
            let message = format!("must be a positive number of seconds, found {t}");
            return Err(self.err(line, SyntaxError::BadValue { field: "Frame Time".into(), message }));
        }
        let (rest, line) = self.cursor.rest_of_line();
        if !rest.is_empty() {
            let expected = "the end of the line after Frame Time";
            return Err(self.err(line, SyntaxError::Expected { expected, found: text(rest) }));
        }
        Ok(t)
    }

    /// The motion lines: `declared` of them, each with the skeleton's channel count of values. Blank
    /// lines are skipped. Lines beyond `declared` (assimp writes one more than it declares) are left
    /// with a warning; fewer lines than declared are an error, or (lenient) a warning.
    fn motion(
        &mut self,
        skeleton: &Skeleton,
        declared: usize,
        frames_line: usize,
        opts: ReadOptions,
    ) -> Result<Vec<f64>> {
        let columns = skeleton.channel_count();
        let room = self.cursor.remaining() / 2 / columns.max(1);
        let mut values = Vec::with_capacity(declared.min(room) * columns);
        let mut frames = 0;
        while let Some((line_text, line)) = self.cursor.next_line() {
            if line_text.is_empty() {
                continue;
            }
            if frames == declared {
                let found = declared + 1 + self.count_nonblank_lines();
                tracing::warn!(
                    "{}:{line}: 'Frames: {declared}' but {found} motion lines are present; reading the first \
                     {declared}",
                    self.path.display()
                );
                return Ok(values);
            }
            self.motion_line(line_text, line, frames, skeleton, &mut values)?;
            frames += 1;
        }
        if frames < declared {
            let kind = SyntaxError::MissingFrames { declared, found: frames };
            if !opts.lenient {
                return Err(self.err(frames_line, kind));
            }
            tracing::warn!("{}:{frames_line}: {}", self.path.display(), kind);
        }
        Ok(values)
    }

    fn count_nonblank_lines(&mut self) -> usize {
        std::iter::from_fn(|| self.cursor.next_line()).filter(|(l, _)| !l.is_empty()).count()
    }

    fn motion_line(
        &self,
        line_text: &[u8],
        line: usize,
        frame: usize,
        skeleton: &Skeleton,
        values: &mut Vec<f64>,
    ) -> Result<()> {
        let columns = skeleton.channel_count();
        let start = values.len();
        let mut found = 0;
        for tok in fields(line_text) {
            if found < columns {
                let field = || motion_field(skeleton, frame, found);
                values.push(number(tok, field).map_err(|k| self.err(line, k))?);
            }
            found += 1;
        }
        if found != columns {
            values.truncate(start);
            return Err(self.err(line, SyntaxError::ValueCount { frame, expected: columns, found }));
        }
        Ok(())
    }
}

/// `joint 'Hips'`, for messages.
fn joint_owner(joint: &Joint) -> String {
    format!("joint '{}'", joint.name)
}

/// `the End Site of 'Head'`, for messages.
fn site_owner(joint: &Joint) -> String {
    format!("the End Site of '{}'", joint.name)
}

/// Names a motion value for an error message: frame, 1-based column, joint and channel.
fn motion_field(skeleton: &Skeleton, frame: usize, column: usize) -> String {
    match skeleton.channel_at(column) {
        Some((joint, channel)) => format!("frame {frame}, value {} ({} {channel})", column + 1, joint.name),
        None => format!("frame {frame}, value {}", column + 1),
    }
}

#[cfg(test)]
#[path = "reader_tests.rs"]
mod tests;
