//! A procedural mannequin: a closed tube along every bone of the skeleton's rest pose, skinned to the
//! bone's joint (and half to the joint it reaches), so that any glTF viewer shows a character.

use glam::{DVec3, Vec3};

/// A skinned triangle mesh in the rest pose, in metres.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SkinnedMesh {
    pub positions: Vec<Vec3>,
    /// Unit normals, one per vertex.
    pub normals: Vec<Vec3>,
    /// Up to four joint indices per vertex (into the skeleton's joints), unused ones with weight 0.
    pub joints: Vec<[u16; 4]>,
    /// Their weights, summing to 1.
    pub weights: Vec<[f32; 4]>,
    /// Counter-clockwise triangles, seen from outside.
    pub indices: Vec<u32>,
}

/// Sides of every tube.
const SIDES: usize = 8;

/// The tubes' radius for a limb of `length_m`: thick arms and legs, thin fingers.
fn limb_radius_m(length_m: f64) -> f64 {
    (0.15 * length_m).clamp(0.004, 0.05)
}

/// One bone: from `start` (the position of joint `joint`) to `end`, where joint `to` sits if the bone
/// ends at a joint (`None` at an End Site).
pub(crate) struct Bone {
    pub joint: usize,
    pub to: Option<usize>,
    pub start: DVec3,
    pub end: DVec3,
    /// The tube's radius where the body is not a limb (the torso, the neck, the head); else by length.
    pub radius_m: Option<f64>,
}

impl SkinnedMesh {
    /// A tube for every bone longer than a millimetre.
    pub(crate) fn mannequin(bones: &[Bone]) -> Self {
        let mut mesh = SkinnedMesh::default();
        for bone in bones.iter().filter(|b| (b.end - b.start).length() > 1e-3) {
            mesh.tube(bone);
        }
        mesh
    }

    /// A closed tube: two rings of [`SIDES`] vertices with radial normals, and two caps with axial ones.
    /// The start follows `bone.joint`; the end is shared half and half with `bone.to`, which bends
    /// the surface smoothly at the joint.
    fn tube(&mut self, bone: &Bone) {
        let axis = (bone.end - bone.start).normalize();
        let (u, v) = axis.any_orthonormal_pair();
        let r = bone.radius_m.unwrap_or_else(|| limb_radius_m((bone.end - bone.start).length()));
        let own = [bone.joint as u16, 0, 0, 0];
        let rigid = [1.0, 0.0, 0.0, 0.0];
        let (end_joints, end_weights) = match bone.to {
            Some(to) => ([bone.joint as u16, to as u16, 0, 0], [0.5, 0.5, 0.0, 0.0]),
            None => (own, rigid),
        };
        let ends = [(bone.start, own, rigid, -axis), (bone.end, end_joints, end_weights, axis)];
        let radial = |k: usize| {
            let a = std::f64::consts::TAU * k as f64 / SIDES as f64;
            u * a.cos() + v * a.sin()
        };
        // The side: ring vertices of both ends, then the side's quads.
        let side = self.positions.len() as u32;
        for &(centre, joints, weights, _) in &ends {
            for k in 0..SIDES {
                self.push(centre + radial(k) * r, radial(k), joints, weights);
            }
        }
        let n = SIDES as u32;
        for k in 0..n {
            let (a, b) = (side + k, side + (k + 1) % n);
            self.indices.extend([a, b, b + n, a, b + n, a + n]);
        }
        // The caps: a centre and a ring with the axial normal, fanned.
        for (end, &(centre, joints, weights, normal)) in ends.iter().enumerate() {
            let hub = self.positions.len() as u32;
            self.push(centre, normal, joints, weights);
            for k in 0..SIDES {
                self.push(centre + radial(k) * r, normal, joints, weights);
            }
            for k in 0..n {
                let (a, b) = (hub + 1 + k, hub + 1 + (k + 1) % n);
                // The start cap faces −axis, the end cap +axis: opposite windings.
                self.indices.extend(if end == 0 { [hub, b, a] } else { [hub, a, b] });
            }
        }
    }

    fn push(&mut self, position: DVec3, normal: DVec3, joints: [u16; 4], weights: [f32; 4]) {
        self.positions.push(position.as_vec3());
        self.normals.push(normal.as_vec3());
        self.joints.push(joints);
        self.weights.push(weights);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_tube_is_closed_outward_facing_and_weighted() {
        let bone = Bone {
            joint: 2,
            to: Some(3),
            start: DVec3::ZERO,
            end: DVec3::new(0.0, 0.3, 0.0),
            radius_m: None,
        };
        let mesh = SkinnedMesh::mannequin(&[bone]);
        assert_eq!(mesh.positions.len(), 4 * SIDES + 2);
        assert_eq!(mesh.indices.len(), 3 * (2 * SIDES + 2 * SIDES));
        // Closed: every edge is used once in each direction.
        let mut edges = std::collections::HashMap::new();
        let key =
            |p: Vec3| [(p.x * 1e4).round() as i64, (p.y * 1e4).round() as i64, (p.z * 1e4).round() as i64];
        for t in mesh.indices.chunks(3) {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges
                    .entry((key(mesh.positions[a as usize]), key(mesh.positions[b as usize])))
                    .or_insert(0) += 1;
            }
        }
        for (&(a, b), &count) in &edges {
            assert_eq!(edges.get(&(b, a)), Some(&count), "edge {a:?} → {b:?} is not matched");
        }
        // Outward: every triangle's normal points away from the axis or along the caps' normals.
        let centre = Vec3::new(0.0, 0.15, 0.0);
        for t in mesh.indices.chunks(3) {
            let [a, b, c] = [0, 1, 2].map(|i| mesh.positions[t[i] as usize]);
            let normal = (b - a).cross(c - a);
            assert!(normal.dot((a + b + c) / 3.0 - centre) > 0.0, "triangle {t:?} faces inward");
        }
        for (j, w) in mesh.joints.iter().zip(&mesh.weights) {
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6 && j[0] == 2);
        }
        assert!(mesh.joints.iter().any(|j| j[1] == 3), "the end is shared with the next joint");
    }
}
