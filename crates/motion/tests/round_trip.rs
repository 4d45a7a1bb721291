//! Property tests: random skeletons (any depth, any channel subset and order, End Sites, odd names)
//! and random motions survive a write and a read; Euler values survive local poses and back.

use glam::{DQuat, DVec3};
use motion::{Bvh, Channel, Joint, ReadOptions, Skeleton};
use proptest::prelude::*;

/// One joint as drawn: how many levels to climb from the previous joint before attaching (so the
/// order stays depth-first), a name stem, channel order and count, offset, End Site.
type JointSpec = (usize, String, Vec<usize>, usize, [f64; 3], Option<[f64; 3]>);

fn joint_spec() -> impl Strategy<Value = JointSpec> {
    (
        0usize..4,
        "[A-Za-z][A-Za-z0-9_:]{0,7}( [A-Za-z]{1,3})?",
        Just((0..6).collect::<Vec<usize>>()).prop_shuffle(),
        0usize..=6,
        prop::array::uniform3(-500.0f64..500.0),
        prop::option::of(prop::array::uniform3(-50.0f64..50.0)),
    )
}

/// A skeleton in depth-first order from the drawn joints; the first joint is a root.
fn skeleton(specs: Vec<JointSpec>) -> Skeleton {
    let mut path: Vec<usize> = Vec::new();
    let mut joints = Vec::new();
    for (j, (climb, stem, order, count, offset, site)) in specs.into_iter().enumerate() {
        path.truncate(path.len().saturating_sub(climb));
        let channels: Vec<Channel> = order[..count].iter().map(|&k| Channel::ALL[k]).collect();
        joints.push(Joint {
            name: format!("{stem}_{j}"),
            parent: path.last().copied(),
            offset: DVec3::from_array(offset),
            channels,
            end_site: site.map(DVec3::from_array),
        });
        path.push(j);
    }
    Skeleton { joints }
}

fn motion() -> impl Strategy<Value = Bvh> {
    (prop::collection::vec(joint_spec(), 1..10), 1usize..6, 0.001f64..1.0).prop_flat_map(
        |(specs, frames, dt)| {
            let skeleton = skeleton(specs);
            let n = frames * skeleton.channel_count();
            prop::collection::vec(-720.0f64..720.0, n).prop_map(move |values| Bvh {
                skeleton: skeleton.clone(),
                frame_time_s: dt,
                values,
            })
        },
    )
}

fn angle_between(a: DQuat, b: DQuat) -> f64 {
    let d = a.conjugate() * b;
    2.0 * d.xyz().length().atan2(d.w.abs())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn write_then_read_gives_the_same_motion(bvh in motion()) {
        let text = bvh.to_string();
        let back = Bvh::parse(&text, "generated.bvh", ReadOptions::default()).map_err(|e| TestCaseError::fail(format!("{e}\n{text}")))?;
        prop_assert_eq!(back.frame_time_s, bvh.frame_time_s);
        prop_assert_eq!(back.frames(), bvh.frames());
        prop_assert_eq!(back.skeleton.joints.len(), bvh.skeleton.joints.len());
        for (a, b) in back.skeleton.joints.iter().zip(&bvh.skeleton.joints) {
            prop_assert_eq!((&a.name, a.parent, &a.channels), (&b.name, b.parent, &b.channels));
            prop_assert!((a.offset - b.offset).abs().max_element() <= 5e-7);
            prop_assert_eq!(a.end_site.is_some(), b.end_site.is_some());
        }
        for (a, b) in back.values.iter().zip(&bvh.values) {
            prop_assert!((a - b).abs() <= 5e-7 + 1e-12, "{} vs {}", a, b);
        }
    }

    #[test]
    fn channel_values_survive_local_poses_and_back(bvh in motion()) {
        let pose = bvh.local_pose();
        let again = Bvh::from_local_pose(&bvh.skeleton, &pose, bvh.frame_time_s).unwrap();
        let pose2 = again.local_pose();
        for (i, (a, b)) in pose.rot.iter().zip(&pose2.rot).enumerate() {
            let err = angle_between(*a, *b);
            prop_assert!(err < 1e-6, "rotation {} differs by {} rad", i, err);
        }
        prop_assert_eq!(&pose.pos, &pose2.pos);
        // Re-encoding again is stable: the same angles come back.
        let third = Bvh::from_local_pose(&bvh.skeleton, &pose2, bvh.frame_time_s).unwrap();
        for (a, b) in third.values.iter().zip(&again.values) {
            prop_assert!((a - b).abs() < 1e-6, "{} vs {}", a, b);
        }
    }
}
