"""Certification: proofs that a joint-space curve stays within the joint limits and outside
every collision region, between samples too (:mod:`.continuous`), on the capsule model or
the URDF meshes (:mod:`.regions`), for the solver's splines and for trajectory files."""
