"""The paper's learned policy: the BEV-augmented graph network, offline IQL with the MMD term, its data."""
