"""Full-resolution reference: the road window at the scan's own resolution under the rigid
formulation (reference.nc), and the validation of the interfacial springs against it."""
