//! Motion as JSON for engines: the skeleton once, then frames of channel values in BVH order
//! (positions in the BVH's units, rotations in degrees, each joint's channels in its listed order).

use motion::{Bvh, Skeleton};
use serde_json::{json, Value};

/// The joints: name, parent index (null for the root), rest offset, channel names.
pub fn joints(skeleton: &Skeleton) -> Value {
    let joints: Vec<Value> = skeleton
        .joints
        .iter()
        .map(|j| {
            let channels: Vec<String> = j.channels.iter().map(|c| c.to_string()).collect();
            let offset = [j.offset.x, j.offset.y, j.offset.z];
            json!({ "name": j.name, "parent": j.parent, "offset": offset, "channels": channels })
        })
        .collect();
    Value::Array(joints)
}

/// The frames `(frames, channels)` as arrays of numbers.
pub fn frames(bvh: &Bvh) -> Value {
    Value::Array((0..bvh.frames()).map(|f| json!(bvh.frame(f))).collect())
}

/// A whole motion: `{ fps, frame_time_s, frames, joints, motion }`.
pub fn motion(bvh: &Bvh) -> Value {
    json!({
        "fps": bvh.fps(),
        "frame_time_s": bvh.frame_time_s,
        "frames": bvh.frames(),
        "joints": joints(&bvh.skeleton),
        "motion": frames(bvh),
    })
}
