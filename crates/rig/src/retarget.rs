//! Motion of one humanoid skeleton onto another with other names, proportions, rest poses and joint
//! counts. Each humanoid bone both rigs have takes the source's world rotation, turned so that its
//! rest direction matches the source's (a T-pose and an A-pose differ only there), then swung so
//! that the bone points where the source's bone points on that frame (the source may have joints in
//! between that the target lacks). Target joints without a source keep their rest rotation. The hips
//! move as the source's, scaled by the ratio of the rigs' leg lengths.

use crate::humanoid::{RigMap, BONES};
use crate::Error;
use glam::{DQuat, DVec3};
use motion::pose::LocalPose;
use motion::{Bvh, Skeleton};

/// What [`retarget`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct Report {
    /// The humanoid bones carried over: (bone, source joint, target joint).
    pub bones: Vec<(String, String, String)>,
    /// Target joints that got no source motion (they keep their rest rotation).
    pub unmatched: Vec<String>,
    /// Target units per source unit of the hips' motion (the legs' length ratio).
    pub scale: f64,
}

/// Below this length (in the file's units) a bone has no direction.
const EPS: f64 = 1e-6;

/// `source` motion on the `target` skeleton, with the skeletons' humanoid bones from `source_map`
/// and `target_map` (see [`RigMap::detect`]). The result has the target's joints and channels and the
/// source's frame rate.
pub fn retarget(
    source: &Bvh,
    source_map: &RigMap,
    target: &Skeleton,
    target_map: &RigMap,
) -> Result<(Bvh, Report), Error> {
    let hips = target_map.joints[0].ok_or_else(|| Error::Map("the target has no hips".into()))?;
    let rest = Rest::of_bvh(target, hips);
    let (pose, report) = solve(source, source_map, &rest, target_map)?;
    Ok((Bvh::from_local_pose(target, &pose, source.frame_time_s)?, report))
}

/// A skeleton to retarget onto, in its rest pose (the pose its mesh was bound in): joints listed
/// parents first.
pub(crate) struct Rest<'a> {
    pub skeleton: &'a Skeleton,
    /// Each joint's rest rotation relative to its parent (the identity for a BVH).
    pub local_rot: Vec<DQuat>,
    /// Each joint's rest translation relative to its parent (a BVH's OFFSET).
    pub local_pos: Vec<DVec3>,
    /// The transform above the root joints (a glTF armature node): rotation, translation, uniform scale.
    pub outer: (DQuat, DVec3, f64),
    /// The joint whose translation carries the hips' motion, and the hips' rest offset below it.
    pub carrier: Option<(usize, DVec3)>,
}

impl<'a> Rest<'a> {
    /// A BVH skeleton: rest rotations are the identity, and the hips' motion goes to the position
    /// channels of the hips or of their nearest ancestor that has them.
    fn of_bvh(skeleton: &'a Skeleton, hips: usize) -> Self {
        let n = skeleton.joints.len();
        Rest {
            skeleton,
            local_rot: vec![DQuat::IDENTITY; n],
            local_pos: skeleton.joints.iter().map(|j| j.offset).collect(),
            outer: (DQuat::IDENTITY, DVec3::ZERO, 1.0),
            carrier: translation_carrier(skeleton, hips),
        }
    }

    /// World rotations and positions of the rest pose.
    fn world(&self) -> (Vec<DQuat>, Vec<DVec3>) {
        let mut rot: Vec<DQuat> = Vec::with_capacity(self.local_rot.len());
        let mut pos: Vec<DVec3> = Vec::with_capacity(self.local_rot.len());
        for (t, joint) in self.skeleton.joints.iter().enumerate() {
            let (prot, ppos) = self.parent_frame(joint.parent.filter(|&p| p < t), &rot, &pos);
            rot.push(prot * self.local_rot[t]);
            pos.push(ppos + prot * (self.local_pos[t] * self.outer.2));
        }
        (rot, pos)
    }

    /// The world rotation and position of a joint's parent (the outer transform for a root).
    fn parent_frame(&self, parent: Option<usize>, rot: &[DQuat], pos: &[DVec3]) -> (DQuat, DVec3) {
        parent.map_or((self.outer.0, self.outer.1), |p| (rot[p], pos[p]))
    }
}

/// The target's local pose on every frame of `source` (rest translations, except the carrier's).
pub(crate) fn solve(
    source: &Bvh,
    source_map: &RigMap,
    target: &Rest,
    target_map: &RigMap,
) -> Result<(LocalPose, Report), Error> {
    let shared: Vec<(usize, usize, usize)> =
        (0..BONES.len()).filter_map(|b| Some((b, source_map.joints[b]?, target_map.joints[b]?))).collect();
    let Some(&(_, source_hips, _)) = shared.iter().find(|&&(b, _, _)| b == 0) else {
        return Err(Error::Map("the rigs share no hips".into()));
    };
    let rest_s = rest_positions(&source.skeleton);
    let (rest_rot_t, rest_t) = target.world();
    let bones: Vec<Carried> = shared
        .iter()
        .map(|&(b, s, t)| Carried::new(b, s, t, &shared, &rest_s, &rest_t, rest_rot_t[t]))
        .collect();
    let scale = leg_ratio(&shared, &rest_s, &rest_t);
    let pose = source.local_pose();
    let (grot_s, gpos_s) = motion::fk::fk(&source.skeleton.parents(), &pose);
    let joints = target.skeleton.joints.len();
    let mut out = LocalPose {
        joints,
        frames: pose.frames,
        rot: Vec::with_capacity(pose.frames * joints),
        pos: Vec::with_capacity(pose.frames * joints),
    };
    let by_target: Vec<Option<&Carried>> =
        (0..joints).map(|t| bones.iter().find(|c| c.target == t)).collect();
    let ns = source.skeleton.joints.len();
    for f in 0..pose.frames {
        let (grot, gpos) = (&grot_s[f * ns..(f + 1) * ns], &gpos_s[f * ns..(f + 1) * ns]);
        let hips_at = gpos[source_hips] * scale;
        let (mut world_rot, mut world_pos) = (Vec::with_capacity(joints), Vec::with_capacity(joints));
        for (t, joint) in target.skeleton.joints.iter().enumerate() {
            let (prot, ppos) = target.parent_frame(joint.parent.filter(|&p| p < t), &world_rot, &world_pos);
            let rot = by_target[t].map_or(prot * target.local_rot[t], |c| c.world_rotation(grot, gpos));
            let mut local_pos = target.local_pos[t];
            if let Some((_, below)) = target.carrier.filter(|(c, _)| *c == t) {
                // Where this joint must be for the hips (`below` it, through joints at rest) to land.
                local_pos =
                    prot.inverse() * (hips_at - rot * (below * target.outer.2) - ppos) / target.outer.2;
            }
            world_pos.push(ppos + prot * (local_pos * target.outer.2));
            world_rot.push(rot);
            out.rot.push((prot.inverse() * rot).normalize());
            out.pos.push(local_pos);
        }
    }
    let (src, tgt) = (&source.skeleton, target.skeleton);
    let name = |s: &Skeleton, j: usize| s.joints[j].name.clone();
    let report = Report {
        bones: shared.iter().map(|&(b, s, t)| (BONES[b].name.clone(), name(src, s), name(tgt, t))).collect(),
        unmatched: (0..joints).filter(|t| by_target[*t].is_none()).map(|t| name(tgt, t)).collect(),
        scale,
    };
    Ok((out, report))
}

/// One humanoid bone carried from a source joint to a target joint.
struct Carried {
    source: usize,
    target: usize,
    /// The target joint's world rotation while the source is at rest: its rest world rotation,
    /// turned so that its bone points along the source's rest bone.
    align: DQuat,
    /// The source joint that gives the bone's direction, and the bone's rest direction in the source.
    toward: Option<(usize, DVec3)>,
}

impl Carried {
    fn new(
        b: usize,
        source: usize,
        target: usize,
        shared: &[(usize, usize, usize)],
        rest_s: &[DVec3],
        rest_t: &[DVec3],
        rest_rot_t: DQuat,
    ) -> Self {
        let next = BONES[b].next.iter().find_map(|n| shared.iter().find(|(nb, _, _)| nb == n));
        let directions = next.and_then(|&(_, ns, nt)| {
            let (ds, dt) = (rest_s[ns] - rest_s[source], rest_t[nt] - rest_t[target]);
            (ds.length() > EPS && dt.length() > EPS).then(|| (ns, ds.normalize(), dt.normalize()))
        });
        match directions {
            Some((ns, ds, dt)) => {
                let align = DQuat::from_rotation_arc(dt, ds) * rest_rot_t;
                Carried { source, target, align, toward: Some((ns, ds)) }
            }
            None => Carried { source, target, align: rest_rot_t, toward: None },
        }
    }

    /// The target joint's world rotation on a frame of the source's world rotations and positions.
    fn world_rotation(&self, grot: &[DQuat], gpos: &[DVec3]) -> DQuat {
        let rot = grot[self.source] * self.align;
        let Some((next, rest_dir)) = self.toward else { return rot };
        let (now, want) = (grot[self.source] * rest_dir, gpos[next] - gpos[self.source]);
        if want.length() < EPS {
            return rot;
        }
        DQuat::from_rotation_arc(now.normalize(), want.normalize()) * rot
    }
}

/// World positions of a skeleton's joints in its rest pose (every rotation the identity), file units.
pub(crate) fn rest_positions(skeleton: &Skeleton) -> Vec<DVec3> {
    let mut rest: Vec<DVec3> = Vec::with_capacity(skeleton.joints.len());
    for joint in &skeleton.joints {
        let parent = joint.parent.filter(|&p| p < rest.len()).map_or(DVec3::ZERO, |p| rest[p]);
        rest.push(parent + joint.offset);
    }
    rest
}

/// Target over source leg length (upper leg to foot, left then right), else hips-to-head height, else 1.
fn leg_ratio(shared: &[(usize, usize, usize)], rest_s: &[DVec3], rest_t: &[DVec3]) -> f64 {
    let joint = |name: &str| shared.iter().find(|(b, _, _)| BONES[*b].name == name).map(|&(_, s, t)| (s, t));
    let chains = [
        ["leftUpperLeg", "leftLowerLeg", "leftFoot"],
        ["rightUpperLeg", "rightLowerLeg", "rightFoot"],
        ["hips", "neck", "head"],
    ];
    for chain in chains {
        let Some(js) = chain.iter().map(|n| joint(n)).collect::<Option<Vec<_>>>() else { continue };
        let length = |rest: &[DVec3], pick: fn(&(usize, usize)) -> usize| {
            js.windows(2).map(|w| (rest[pick(&w[1])] - rest[pick(&w[0])]).length()).sum::<f64>()
        };
        let (ls, lt) = (length(rest_s, |p| p.0), length(rest_t, |p| p.1));
        if ls > EPS && lt > EPS {
            return lt / ls;
        }
    }
    1.0
}

/// The target joint whose position channels carry the hips' motion (the hips, or the nearest ancestor
/// with position channels), and the hips' rest offset below it.
fn translation_carrier(target: &Skeleton, hips: usize) -> Option<(usize, DVec3)> {
    let mut below = DVec3::ZERO;
    let mut at = hips;
    loop {
        let joint = &target.joints[at];
        if joint.channels.iter().any(|c| !c.is_rotation()) {
            return Some((at, below));
        }
        below += joint.offset;
        at = joint.parent?;
    }
}
