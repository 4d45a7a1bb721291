//! Skeletons: joints with their parents, rest offsets and BVH channels.

use glam::DVec3;
use std::fmt;

/// One BVH channel: a translation along, or a rotation about, one axis of the joint's parent frame.
///
/// Positions are in the file's units; rotations are in degrees in a file and in radians in
/// [`crate::rotation`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// All six, in the order X/Y/Z position then X/Y/Z rotation.
    pub const ALL: [Channel; 6] = [
        Channel::Xposition,
        Channel::Yposition,
        Channel::Zposition,
        Channel::Xrotation,
        Channel::Yrotation,
        Channel::Zrotation,
    ];

    /// The name as a BVH file writes it, e.g. `"Zrotation"`.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    /// Parses a channel name; case-insensitive (`"zrotation"` is accepted), `None` for anything else.
    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name().eq_ignore_ascii_case(name))
    }

    /// The axis: 0 = X, 1 = Y, 2 = Z.
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }

    /// True for the three rotation channels.
    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrotation | Channel::Yrotation | Channel::Zrotation)
    }
}

impl fmt::Display for Channel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// One joint of a [`Skeleton`].
#[derive(Clone, Debug, PartialEq)]
pub struct Joint {
    /// The name as written after `ROOT`/`JOINT` (may hold colons or spaces, e.g. `mixamorig:Hips`).
    pub name: String,
    /// Index of the parent joint in [`Skeleton::joints`] (always smaller than this joint's); `None` for a root.
    pub parent: Option<usize>,
    /// The `OFFSET`: rest translation from the parent, in file units.
    pub offset: DVec3,
    /// The `CHANNELS`, in the order the file lists them (the order of the values on a motion line).
    pub channels: Vec<Channel>,
    /// The `OFFSET` of this joint's `End Site`, if it has one. End Sites are not joints.
    pub end_site: Option<DVec3>,
}

/// A hierarchy of joints in file (depth-first) order: a parent always comes before its children.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

impl Skeleton {
    /// Parent index of every joint (`None` for roots), in joint order.
    pub fn parents(&self) -> Vec<Option<usize>> {
        self.joints.iter().map(|j| j.parent).collect()
    }

    /// Index of the joint called `name` (exact, case-sensitive match).
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Number of values on one motion line: the sum of all joints' channel counts.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// For every joint, the column of its first channel on a motion line.
    pub fn channel_starts(&self) -> Vec<usize> {
        let mut start = 0;
        self.joints
            .iter()
            .map(|j| {
                let s = start;
                start += j.channels.len();
                s
            })
            .collect()
    }

    /// The joint and channel of motion-line column `column`, if the column exists.
    pub fn channel_at(&self, column: usize) -> Option<(&Joint, Channel)> {
        let mut start = 0;
        for joint in &self.joints {
            if column < start + joint.channels.len() {
                return Some((joint, joint.channels[column - start]));
            }
            start += joint.channels.len();
        }
        None
    }

    /// The End Sites as (owning joint index, OFFSET), in file order.
    pub fn end_sites(&self) -> Vec<(usize, DVec3)> {
        self.joints.iter().enumerate().filter_map(|(i, j)| j.end_site.map(|o| (i, o))).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn joint(name: &str, parent: Option<usize>, channels: Vec<Channel>) -> Joint {
        Joint { name: name.into(), parent, offset: DVec3::ZERO, channels, end_site: None }
    }

    #[test]
    fn channel_names_round_trip_case_insensitively() {
        for c in Channel::ALL {
            assert_eq!(Channel::from_name(c.name()), Some(c));
            assert_eq!(Channel::from_name(&c.name().to_uppercase()), Some(c));
        }
        assert_eq!(Channel::from_name("Wrotation"), None);
    }

    #[test]
    fn columns_map_to_joints_and_channels() {
        use Channel::*;
        let s = Skeleton {
            joints: vec![
                joint("Hips", None, vec![Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation]),
                joint("Spine", Some(0), vec![]),
                joint("Head", Some(1), vec![Xrotation, Yrotation]),
            ],
        };
        assert_eq!(s.channel_count(), 8);
        assert_eq!(s.channel_starts(), vec![0, 6, 6]);
        assert_eq!(s.parents(), vec![None, Some(0), Some(1)]);
        assert_eq!(s.index_of("Head"), Some(2));
        assert_eq!(s.index_of("head"), None);
        let (j, c) = s.channel_at(7).unwrap();
        assert_eq!((j.name.as_str(), c), ("Head", Yrotation));
        assert!(s.channel_at(8).is_none());
    }
}
