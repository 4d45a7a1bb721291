//! Motion: skeletons, BVH, rotations, forward kinematics, ZeroEGGS features.
