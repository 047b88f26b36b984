"""The learners, numpy only: the fuzzy partition, conventional Q, the paper's fuzzy weighted-action
Q, FQL, and the oracle. Imports neither MuJoCo nor dm_control nor any other omniq subpackage."""
