//! Fuzzes the BVH reader: any bytes must give a motion or an error, never a panic; what it reads must
//! survive local poses and forward kinematics, and a canonical write must read back to the same
//! skeleton and frame count with values equal to print precision.
#![no_main]

use libfuzzer_sys::fuzz_target;
use motion::{Bvh, ReadOptions};

fuzz_target!(|data: &[u8]| {
    for lenient in [false, true] {
        let Ok(bvh) = Bvh::parse_bytes(data, "fuzz.bvh", ReadOptions { lenient }) else { continue };
        let pose = bvh.local_pose();
        let _ = motion::fk(&bvh.skeleton.parents(), &pose);
        let text = bvh.to_string();
        let back =
            Bvh::parse(&text, "rewritten.bvh", ReadOptions::default()).expect("canonical output reads back");
        assert_eq!(back.skeleton.joints.len(), bvh.skeleton.joints.len());
        assert_eq!(back.frames(), bvh.frames());
        for (a, b) in back.values.iter().zip(&bvh.values) {
            assert!((a - b).abs() <= 5e-7 + b.abs() * 1e-15, "{a} vs {b}");
        }
    }
});
