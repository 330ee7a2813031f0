"""The road side of stage 2: scans read and cleaned, synthetic roads, windows, texture measures.

Data flow inside this room: :mod:`.readers` (files to a height DataArray) and :mod:`.synthetic`
(recipes to one) feed :mod:`.cleaning` and :mod:`.windows` (the road of a config and its contact
windows); :mod:`.texture` holds the texture measures (MPD, rms, spectra) that :mod:`.describe`
reports; :mod:`.positions` names the paper's positions A-D on the bundled road.
"""
