"""The contact solver of stage 2: greens.nc + springs.nc + loading -> contact.nc.

:mod:`.operator` (the influence operator), :mod:`.history` (the convolution with past forces),
:mod:`.newton` (one step: springs by Newton-Raphson with an active set, rigid by a primal-dual
active set), :mod:`._kernels` (the compiled twins of the hot parts of :mod:`.newton`),
:mod:`.loading` (approach histories), :mod:`.drivers` (quasi-static curves and time stepping) and
:mod:`.dataset` (the contact stage and contact.nc).
"""
