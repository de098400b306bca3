//! Motion capture: BVH, forward kinematics, canonical joints, track files, evaluation.
