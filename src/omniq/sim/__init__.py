"""The physics layer: MuJoCo only. Model loading and structure, named accessors, the IK layer and
ramp, open-loop drives and offscreen rendering. Imports no other omniq subpackage."""
