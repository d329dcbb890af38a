"""``fabgen design``: from the requirements to the lightest (or softest in twist) buildable wing.

:mod:`~fabgen.design.variables` (the widths and what they set), :mod:`~fabgen.design.responses`
(the checked responses of a linearised as-built wing, with adjoint gradients),
:mod:`~fabgen.design.optimise` (the trust-region SLSQP inside checks as built),
:mod:`~fabgen.design.run` (the discrete choices, in parallel) and :mod:`~fabgen.design.report`
(the winning spec, design.json / design.md, tradeoff.png).
"""
