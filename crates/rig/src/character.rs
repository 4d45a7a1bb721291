//! A user's character: a self-contained `.glb` with a skinned humanoid (Mixamo, Ready Player Me, VRM
//! exported to glTF, Unreal's mannequin, …), animated with motion retargeted onto its rig.

use crate::glb::{parse_container, Builder};
use crate::retarget::{solve, Rest};
use crate::{Error, Report, RigMap};
use glam::{DMat4, DQuat, DVec3};
use gltf_json as json;
use motion::skeleton::Joint;
use motion::{Bvh, Skeleton};
use std::path::Path;

/// A rigged character read from a `.glb`: its document, and its first skin's joints as a skeleton in
/// the file's default pose (the pose it was bound in).
pub struct Character {
    file: Builder,
    /// The skin's joints as node indices, parents first.
    nodes: Vec<usize>,
    skeleton: Skeleton,
    rest_rot: Vec<DQuat>,
    /// The transform above the top joint (the armature node, if any).
    outer: (DQuat, DVec3, f64),
}

impl Character {
    /// Reads the `.glb` at `path`.
    pub fn read(path: &Path) -> Result<Self, Error> {
        let bytes = std::fs::read(path).map_err(|e| Error::Glb(format!("{}: {e}", path.display())))?;
        Self::parse(&bytes, &path.display().to_string())
    }

    /// Parses the bytes of a `.glb`, `what` naming it in errors.
    pub fn parse(bytes: &[u8], what: &str) -> Result<Self, Error> {
        let file = parse_container(bytes, what)?;
        let root = &file.root;
        let skin = root
            .skins
            .first()
            .ok_or_else(|| Error::Glb(format!("{what}: no skin (not a rigged character)")))?;
        let parents = node_parents(root);
        let in_skin: Vec<usize> = skin.joints.iter().map(|j| j.value()).collect();
        if in_skin.iter().any(|&n| n >= root.nodes.len()) {
            return Err(Error::Glb(format!("{what}: a skin joint is not a node")));
        }
        let joint_parent = |n: usize| ancestors(&parents, n).find(|a| in_skin.contains(a));
        let depth = |n: usize| ancestors(&parents, n).count();
        let mut nodes = in_skin.clone();
        nodes.sort_by_key(|&n| depth(n));
        let local: Vec<(DQuat, DVec3)> = nodes
            .iter()
            .map(|&n| {
                let (_, rotation, translation) = trs(&root.nodes[n]);
                (rotation, translation)
            })
            .collect();
        let joints = nodes
            .iter()
            .zip(&local)
            .map(|(&n, &(_, translation))| Joint {
                name: root.nodes[n].name.clone().unwrap_or_else(|| format!("node{n}")),
                parent: joint_parent(n).and_then(|p| nodes.iter().position(|&q| q == p)),
                offset: translation,
                channels: Vec::new(),
                end_site: None,
            })
            .collect();
        let outer = match parents[nodes[0]] {
            Some(p) => {
                let (scale, rotation, translation) =
                    world_matrix(root, &parents, p).to_scale_rotation_translation();
                (rotation, translation, scale.x)
            }
            None => (DQuat::IDENTITY, DVec3::ZERO, 1.0),
        };
        let rest_rot = local.iter().map(|l| l.0).collect();
        Ok(Character { file, nodes, skeleton: Skeleton { joints }, rest_rot, outer })
    }

    /// The skin's joints as a skeleton (names, parents, rest translations), for [`RigMap`].
    pub fn skeleton(&self) -> &Skeleton {
        &self.skeleton
    }

    /// The character's `.glb` with `source` retargeted onto it as its first animation, `ohgesture`
    /// (the file's own animations follow). `map` names the character's humanoid bones.
    pub fn animate(
        mut self,
        source: &Bvh,
        source_map: &RigMap,
        map: &RigMap,
    ) -> Result<(Vec<u8>, Report), Error> {
        let hips = map.joints[0].ok_or_else(|| Error::Map("the character has no hips".into()))?;
        let rest = Rest {
            skeleton: &self.skeleton,
            local_rot: self.rest_rot.clone(),
            local_pos: self.skeleton.joints.iter().map(|j| j.offset).collect(),
            outer: self.outer,
            carrier: Some((hips, DVec3::ZERO)),
        };
        let (pose, report) = solve(source, source_map, &rest, map)?;
        let nodes: Vec<_> = self.nodes.iter().map(|&n| json::Index::new(n as u32)).collect();
        let translated: Vec<bool> = (0..nodes.len()).map(|j| j == hips).collect();
        let animation =
            self.file.pose_animation("ohgesture", &pose, source.frame_time_s, 1.0, &nodes, &translated);
        self.file.root.animations.insert(0, animation);
        Ok((self.file.finish()?, report))
    }
}

/// Each node's parent.
fn node_parents(root: &json::Root) -> Vec<Option<usize>> {
    let mut parents = vec![None; root.nodes.len()];
    for (p, node) in root.nodes.iter().enumerate() {
        for child in node.children.iter().flatten() {
            if let Some(slot) = parents.get_mut(child.value()) {
                *slot = Some(p);
            }
        }
    }
    parents
}

/// The ancestors of `node`, nearest first (a cycle in a malformed file ends the walk).
fn ancestors(parents: &[Option<usize>], node: usize) -> impl Iterator<Item = usize> + '_ {
    std::iter::successors(parents[node], |&p| parents[p]).take(parents.len())
}

/// A node's scale, rotation and translation.
fn trs(node: &json::Node) -> (DVec3, DQuat, DVec3) {
    if let Some(m) = node.matrix {
        return DMat4::from_cols_array(&m.map(f64::from)).to_scale_rotation_translation();
    }
    let t = node.translation.map_or(DVec3::ZERO, |t| DVec3::from_array(t.map(f64::from)));
    let r = node.rotation.map_or(DQuat::IDENTITY, |q| DQuat::from_array(q.0.map(f64::from)).normalize());
    let s = node.scale.map_or(DVec3::ONE, |s| DVec3::from_array(s.map(f64::from)));
    (s, r, t)
}

/// A node's world matrix in the default pose.
fn world_matrix(root: &json::Root, parents: &[Option<usize>], node: usize) -> DMat4 {
    let local = |n: usize| {
        let (s, r, t) = trs(&root.nodes[n]);
        DMat4::from_scale_rotation_translation(s, r, t)
    };
    ancestors(parents, node).fold(local(node), |m, a| local(a) * m)
}
