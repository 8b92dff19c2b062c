"""What the diagnosis assumes: the candidate effects, the reduced in-line model and its
likelihood, and the generator of synthetic tables (the full simulation as truth).

Modules: ``effects``, ``design``, ``layout``, ``_integrand``, ``_nodes``, ``_kernels``, ``likelihood``,
``synth``, ``misspecify`` (:mod:`lib.gap` says what each holds).
"""

__all__ = []
