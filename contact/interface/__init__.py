"""The interface of stage 2: what replaces the roughness inside each contact element.

:mod:`.punch` solves the flat circular punch on the tread layer (the stiffness factor kappa);
:mod:`.springs` turns a road window into per-element interfacial laws (springs.nc);
:mod:`.laws` evaluates those laws (and simple analytic ones) for the solver.
"""
