"""Design tools: vectorised sweeps over geometries (``design.sweep``) and
constrained optimisation of a design (``design.optimize``)."""
