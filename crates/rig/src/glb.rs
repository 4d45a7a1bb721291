//! Motion as a binary glTF 2.0 file: every joint a node, one animation (a rotation channel per joint,
//! translation channels where the motion has positions), and optionally the mannequin skinned to it.
//!
//! glTF is metres, Y-up and right-handed, as BVH conventionally is (Y-up, right-handed), so a BVH
//! becomes glTF by its unit alone ([`GlbOptions::unit_m`]).

use crate::mannequin::{Bone, SkinnedMesh};
use crate::Error;
use glam::{DQuat, DVec3, Mat4};
use gltf_json as json;
use json::validation::{Checked::Valid, USize64};
use motion::pose::LocalPose;
use motion::Bvh;
use std::path::Path;

/// What to write.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlbOptions {
    /// Metres per unit of the BVH (0.01 for centimetres, as ZeroEGGS, Mixamo and most mocap write).
    pub unit_m: f64,
    /// A procedural mannequin skinned to the skeleton, or the skeleton's nodes alone.
    pub mesh: MeshKind,
}

impl Default for GlbOptions {
    fn default() -> Self {
        Self { unit_m: 0.01, mesh: MeshKind::Mannequin }
    }
}

/// The mesh of an exported file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MeshKind {
    /// A tube along every bone, skinned (see [`crate::mannequin`]).
    Mannequin,
    /// No mesh: nodes and the animation only.
    None,
}

/// Writes `bvh` as a binary glTF (`.glb`) to `path`, atomically.
pub fn write_glb(bvh: &Bvh, options: &GlbOptions, path: &Path) -> Result<(), Error> {
    let bytes = to_glb(bvh, options)?;
    fileio::write_atomic(path, &bytes)?;
    Ok(())
}

/// `bvh` as the bytes of a binary glTF.
pub fn to_glb(bvh: &Bvh, options: &GlbOptions) -> Result<Vec<u8>, Error> {
    let joints = bvh.skeleton.joints.len();
    if bvh.frames() == 0 || joints == 0 {
        return Err(Error::Empty);
    }
    if joints > usize::from(u16::MAX) {
        return Err(Error::TooManyJoints(joints));
    }
    if !(options.unit_m.is_finite() && options.unit_m > 0.0) {
        return Err(Error::Unit(options.unit_m));
    }
    let mut file = Builder::default();
    let nodes = file.skeleton_nodes(bvh, options.unit_m);
    file.animation(bvh, options.unit_m, &nodes);
    let mut scene_nodes: Vec<_> =
        bvh.skeleton.parents().iter().zip(&nodes).filter(|(p, _)| p.is_none()).map(|(_, n)| *n).collect();
    if options.mesh == MeshKind::Mannequin {
        scene_nodes.push(file.skinned_mannequin(bvh, options.unit_m, &nodes));
    }
    let scene = file.root.push(json::Scene {
        extensions: None,
        extras: Default::default(),
        name: None,
        nodes: scene_nodes,
    });
    file.root.scene = Some(scene);
    file.finish()
}

/// A glTF document and its binary chunk (buffer 0), being filled.
#[derive(Default)]
pub(crate) struct Builder {
    pub root: json::Root,
    pub bin: Vec<u8>,
}

impl Builder {
    /// A node per joint, posed as the first frame; returns their indices, in joint order.
    fn skeleton_nodes(&mut self, bvh: &Bvh, unit_m: f64) -> Vec<json::Index<json::Node>> {
        let pose = bvh.local_pose();
        let first = 0..pose.joints;
        let base = self.root.nodes.len() as u32;
        let parents = bvh.skeleton.parents();
        for (j, joint) in bvh.skeleton.joints.iter().enumerate() {
            let children: Vec<_> = (0..parents.len())
                .filter(|&c| parents[c] == Some(j))
                .map(|c| json::Index::new(base + c as u32))
                .collect();
            let i = first.start + j;
            self.root.nodes.push(json::Node {
                name: Some(joint.name.clone()),
                children: (!children.is_empty()).then_some(children),
                rotation: Some(json::scene::UnitQuaternion(quat_xyzw(pose.rot[i]))),
                translation: Some((pose.pos[i] * unit_m).as_vec3().to_array()),
                ..Default::default()
            });
        }
        (0..pose.joints).map(|j| json::Index::new(base + j as u32)).collect()
    }

    /// One animation: each joint's rotation every frame, and the translation of joints whose
    /// position is animated (those with position channels), sampled linearly at the motion's rate.
    fn animation(&mut self, bvh: &Bvh, unit_m: f64, nodes: &[json::Index<json::Node>]) {
        let translated: Vec<bool> =
            bvh.skeleton.joints.iter().map(|j| j.channels.iter().any(|c| !c.is_rotation())).collect();
        let animation =
            self.pose_animation("motion", &bvh.local_pose(), bvh.frame_time_s, unit_m, nodes, &translated);
        self.root.animations.push(animation);
    }

    /// An animation of `pose` on `nodes` (joint `j` drives `nodes[j]`): every rotation, and the
    /// translations (times `unit_m`) of the joints marked in `translated`.
    pub(crate) fn pose_animation(
        &mut self,
        name: &str,
        pose: &LocalPose,
        frame_time_s: f64,
        unit_m: f64,
        nodes: &[json::Index<json::Node>],
        translated: &[bool],
    ) -> json::Animation {
        let mut rot = pose.rot.clone();
        // Neighbouring keys in one hemisphere, so that slerp takes the short way.
        motion::rotation::unroll(&mut rot, pose.joints);
        let frames = pose.frames;
        let times: Vec<f32> = (0..frames).map(|f| (f as f64 * frame_time_s) as f32).collect();
        let input = self.floats(&times, json::accessor::Type::Scalar, None, true);
        let mut animation = json::Animation {
            extensions: None,
            extras: Default::default(),
            channels: vec![],
            name: Some(name.into()),
            samplers: vec![],
        };
        for (j, &node) in nodes.iter().enumerate() {
            let keys = |f: usize| pose.index(f, j);
            let rotations: Vec<f32> = (0..frames).flat_map(|f| quat_xyzw(rot[keys(f)])).collect();
            let output = self.floats(&rotations, json::accessor::Type::Vec4, None, false);
            add_channel(&mut animation, input, output, node, json::animation::Property::Rotation);
            if translated[j] {
                let positions: Vec<f32> =
                    (0..frames).flat_map(|f| (pose.pos[keys(f)] * unit_m).as_vec3().to_array()).collect();
                let output = self.floats(&positions, json::accessor::Type::Vec3, None, false);
                add_channel(&mut animation, input, output, node, json::animation::Property::Translation);
            }
        }
        animation
    }

    /// The mannequin of the skeleton's rest pose, skinned to `nodes`; returns the mesh's node.
    fn skinned_mannequin(
        &mut self,
        bvh: &Bvh,
        unit_m: f64,
        nodes: &[json::Index<json::Node>],
    ) -> json::Index<json::Node> {
        let rest: Vec<DVec3> =
            crate::retarget::rest_positions(&bvh.skeleton).into_iter().map(|p| p * unit_m).collect();
        let mesh = SkinnedMesh::mannequin(&bones(bvh, &rest, unit_m));
        let inverse_binds: Vec<f32> =
            rest.iter().flat_map(|p| Mat4::from_translation(-p.as_vec3()).to_cols_array()).collect();
        let ibm = self.floats(&inverse_binds, json::accessor::Type::Mat4, None, false);
        let skin = self.root.push(json::Skin {
            extensions: None,
            extras: Default::default(),
            inverse_bind_matrices: Some(ibm),
            joints: nodes.to_vec(),
            name: Some("skeleton".into()),
            skeleton: nodes.first().copied(),
        });
        let primitive = self.primitive(&mesh);
        let mesh = self.root.push(json::Mesh {
            extensions: None,
            extras: Default::default(),
            name: Some("mannequin".into()),
            primitives: vec![primitive],
            weights: None,
        });
        self.root.push(json::Node {
            name: Some("mannequin".into()),
            mesh: Some(mesh),
            skin: Some(skin),
            ..Default::default()
        })
    }

    fn primitive(&mut self, mesh: &SkinnedMesh) -> json::mesh::Primitive {
        use json::accessor::Type::{Vec3, Vec4};
        use json::mesh::Semantic;
        let vertex = Some(json::buffer::Target::ArrayBuffer);
        let flat = |v: &[glam::Vec3]| v.iter().flat_map(|p| p.to_array()).collect::<Vec<f32>>();
        let positions = self.floats(&flat(&mesh.positions), Vec3, vertex, true);
        let normals = self.floats(&flat(&mesh.normals), Vec3, vertex, false);
        let weights = self.floats(&mesh.weights.concat(), Vec4, vertex, false);
        let joints = self.accessor(
            &le_bytes(&mesh.joints.concat(), u16::to_le_bytes),
            mesh.joints.len(),
            json::accessor::ComponentType::U16,
            Vec4,
            vertex,
            None,
        );
        let indices = self.accessor(
            &le_bytes(&mesh.indices, u32::to_le_bytes),
            mesh.indices.len(),
            json::accessor::ComponentType::U32,
            json::accessor::Type::Scalar,
            Some(json::buffer::Target::ElementArrayBuffer),
            None,
        );
        let material = self.root.push(json::Material {
            name: Some("mannequin".into()),
            pbr_metallic_roughness: json::material::PbrMetallicRoughness {
                base_color_factor: json::material::PbrBaseColorFactor([0.72, 0.74, 0.78, 1.0]),
                metallic_factor: json::material::StrengthFactor(0.0),
                roughness_factor: json::material::StrengthFactor(0.6),
                ..Default::default()
            },
            ..Default::default()
        });
        let attributes = [
            (Semantic::Positions, positions),
            (Semantic::Normals, normals),
            (Semantic::Joints(0), joints),
            (Semantic::Weights(0), weights),
        ];
        json::mesh::Primitive {
            attributes: attributes.into_iter().map(|(s, a)| (Valid(s), a)).collect(),
            extensions: None,
            extras: Default::default(),
            indices: Some(indices),
            material: Some(material),
            mode: Valid(json::mesh::Mode::Triangles),
            targets: None,
        }
    }

    /// An accessor of `values` (`ty`-sized elements of f32), with their bounds where glTF wants them
    /// (positions, animation times).
    fn floats(
        &mut self,
        values: &[f32],
        ty: json::accessor::Type,
        target: Option<json::buffer::Target>,
        bounds: bool,
    ) -> json::Index<json::Accessor> {
        let width = ty.multiplicity();
        let bounds = bounds.then(|| {
            let (mut lo, mut hi) = (vec![f32::INFINITY; width], vec![f32::NEG_INFINITY; width]);
            for element in values.chunks_exact(width) {
                for (k, &v) in element.iter().enumerate() {
                    (lo[k], hi[k]) = (lo[k].min(v), hi[k].max(v));
                }
            }
            (lo, hi)
        });
        self.accessor(
            &le_bytes(values, f32::to_le_bytes),
            values.len() / width,
            json::accessor::ComponentType::F32,
            ty,
            target,
            bounds,
        )
    }

    /// A buffer view of `bytes` (4-byte aligned in the binary chunk) and an accessor over all of it.
    fn accessor(
        &mut self,
        bytes: &[u8],
        count: usize,
        component: json::accessor::ComponentType,
        ty: json::accessor::Type,
        target: Option<json::buffer::Target>,
        bounds: Option<(Vec<f32>, Vec<f32>)>,
    ) -> json::Index<json::Accessor> {
        let offset = self.bin.len();
        self.bin.extend_from_slice(bytes);
        self.bin.resize(self.bin.len().next_multiple_of(4), 0);
        let view = self.root.push(json::buffer::View {
            buffer: json::Index::new(0),
            byte_length: USize64::from(bytes.len()),
            byte_offset: Some(USize64::from(offset)),
            byte_stride: None,
            name: None,
            target: target.map(Valid),
            extensions: None,
            extras: Default::default(),
        });
        let (min, max) = match bounds {
            Some((lo, hi)) => (Some(serde_json::json!(lo)), Some(serde_json::json!(hi))),
            None => (None, None),
        };
        self.root.push(json::Accessor {
            buffer_view: Some(view),
            byte_offset: None,
            count: USize64::from(count),
            component_type: Valid(json::accessor::GenericComponentType(component)),
            extensions: None,
            extras: Default::default(),
            type_: Valid(ty),
            min,
            max,
            name: None,
            normalized: false,
            sparse: None,
        })
    }

    /// The GLB container: a 12-byte header, the JSON chunk (padded with spaces) and the binary chunk.
    /// The GLB file: the document with buffer 0 sized to the binary chunk (a new document also
    /// gets its buffer and the generator's name).
    pub(crate) fn finish(mut self) -> Result<Vec<u8>, Error> {
        match self.root.buffers.first_mut() {
            Some(buffer) => buffer.byte_length = USize64::from(self.bin.len()),
            None => {
                self.root.asset.generator = Some(format!("ohgesture {}", env!("CARGO_PKG_VERSION")));
                self.root.buffers = vec![json::Buffer {
                    byte_length: USize64::from(self.bin.len()),
                    name: None,
                    uri: None,
                    extensions: None,
                    extras: Default::default(),
                }];
            }
        }
        container(&self.root, &self.bin)
    }
}

/// The GLB container: a 12-byte header, the JSON chunk (padded with spaces) and the binary chunk.
fn container(root: &json::Root, bin: &[u8]) -> Result<Vec<u8>, Error> {
    let mut text = json::serialize::to_vec(root).map_err(|e| Error::Json(e.to_string()))?;
    text.resize(text.len().next_multiple_of(4), b' ');
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let total = u32::try_from(total).map_err(|_| Error::TooLarge(total))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    for (kind, chunk) in [(b"JSON", text.as_slice()), (b"BIN\0", bin)] {
        out.extend_from_slice(&(chunk.len() as u32).to_le_bytes());
        out.extend_from_slice(kind);
        out.extend_from_slice(chunk);
    }
    Ok(out)
}

/// The document and binary chunk of a GLB file, `what` naming it in errors.
pub(crate) fn parse_container(bytes: &[u8], what: &str) -> Result<Builder, Error> {
    let bad = |why: &str| Error::Glb(format!("{what}: {why}"));
    let word =
        |at: usize| -> Option<u32> { Some(u32::from_le_bytes(bytes.get(at..at + 4)?.try_into().ok()?)) };
    if bytes.get(..4) != Some(b"glTF") || word(4) != Some(2) {
        return Err(bad("not a binary glTF 2.0 file (.glb)"));
    }
    let (mut at, mut root, mut bin) = (12, None, Vec::new());
    while let (Some(length), Some(kind)) = (word(at), bytes.get(at + 4..at + 8)) {
        let chunk =
            bytes.get(at + 8..at + 8 + length as usize).ok_or_else(|| bad("a chunk runs past the end"))?;
        match kind {
            b"JSON" => {
                root = Some(json::Root::from_slice(chunk).map_err(|e| bad(&format!("its JSON: {e}")))?)
            }
            b"BIN\0" => bin = chunk.to_vec(),
            _ => {}
        }
        at += 8 + length as usize;
    }
    let root = root.ok_or_else(|| bad("no JSON chunk"))?;
    if root.buffers.len() != 1 || root.buffers[0].uri.is_some() {
        return Err(bad("expected a self-contained .glb (one buffer, in the file)"));
    }
    bin.resize(bin.len().next_multiple_of(4), 0);
    Ok(Builder { root, bin })
}

fn add_channel(
    animation: &mut json::Animation,
    input: json::Index<json::Accessor>,
    output: json::Index<json::Accessor>,
    node: json::Index<json::Node>,
    path: json::animation::Property,
) {
    let sampler = json::Index::new(animation.samplers.len() as u32);
    animation.samplers.push(json::animation::Sampler {
        extensions: None,
        extras: Default::default(),
        input,
        interpolation: Valid(json::animation::Interpolation::Linear),
        output,
    });
    let target =
        json::animation::Target { extensions: None, extras: Default::default(), node, path: Valid(path) };
    animation.channels.push(json::animation::Channel {
        sampler,
        target,
        extensions: None,
        extras: Default::default(),
    });
}

/// Every bone of the rest pose: parent to child, and joint to End Site. Where the skeleton's names
/// are a known humanoid rig's, the torso, the neck and the head are body-thick.
fn bones(bvh: &Bvh, rest: &[DVec3], unit_m: f64) -> Vec<Bone> {
    let torso = torso_radii(&bvh.skeleton);
    let radius = |from: usize, to: Option<usize>| {
        torso
            .iter()
            .find(|(joint, child, _)| *joint == from && child.is_none_or(|c| Some(c) == to))
            .map(|t| t.2)
    };
    let joints = bvh.skeleton.joints.iter().enumerate();
    let to_children = joints.filter_map(|(j, joint)| {
        let p = joint.parent.filter(|&p| p < j)?;
        Some(Bone { joint: p, to: Some(j), start: rest[p], end: rest[j], radius_m: radius(p, Some(j)) })
    });
    let to_sites = bvh.skeleton.end_sites().into_iter().map(|(p, offset)| Bone {
        joint: p,
        to: None,
        start: rest[p],
        end: rest[p] + offset * unit_m,
        radius_m: radius(p, None),
    });
    to_children.chain(to_sites).collect()
}

/// (joint, the child its bone reaches or `None` for every bone of the joint, radius in metres) of
/// the torso's, the neck's and the head's bones, found by their humanoid names (none for a skeleton
/// of unknown names). The spine's bones are those toward the next spine joint, not the hips' toward
/// the legs nor the chest's toward the shoulders.
fn torso_radii(skeleton: &motion::Skeleton) -> Vec<(usize, Option<usize>, f64)> {
    let Ok(map) = crate::RigMap::detect(skeleton) else { return Vec::new() };
    let joint = |name: &str| crate::humanoid::bone_index(name).and_then(|b| map.joints[b]);
    let spine = ["hips", "spine", "chest", "upperChest", "neck"];
    let mut radii = Vec::new();
    for (k, bone) in spine[..4].iter().enumerate() {
        let (Some(j), Some(next)) = (joint(bone), spine[k + 1..].iter().find_map(|n| joint(n))) else {
            continue;
        };
        if let Some(child) = child_toward(skeleton, j, next) {
            radii.push((j, Some(child), 0.09));
        }
    }
    radii.extend(joint("neck").map(|j| (j, None, 0.04)));
    radii.extend(joint("head").map(|j| (j, None, 0.085)));
    radii
}

/// The child of `joint` on the way down to `descendant`.
fn child_toward(skeleton: &motion::Skeleton, joint: usize, descendant: usize) -> Option<usize> {
    let mut at = descendant;
    for _ in 0..skeleton.joints.len() {
        let parent = skeleton.joints[at].parent?;
        if parent == joint {
            return Some(at);
        }
        at = parent;
    }
    None
}

fn quat_xyzw(q: DQuat) -> [f32; 4] {
    q.normalize().as_quat().to_array()
}

/// `values` as little-endian bytes (glTF's byte order), by `to_le` (`f32::to_le_bytes`, …).
fn le_bytes<T: Copy, const N: usize>(values: &[T], to_le: fn(T) -> [u8; N]) -> Vec<u8> {
    values.iter().flat_map(|&v| to_le(v)).collect()
}
