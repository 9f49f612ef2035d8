"""Skeleton graph of free space, candidate viewpoints, node features and the BEV image."""
