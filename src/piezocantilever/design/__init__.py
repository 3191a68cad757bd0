"""Design tools: vectorised sweeps over geometries (``design.sweep``, with the
right-half-plane zero of ``design.rhp_zero``) and constrained optimisation of
a design (``design.optimize``)."""
