"""Viewpoint selection: the ActiveGS-style expert and baselines behind one interface, paths on the graph, rewards."""
