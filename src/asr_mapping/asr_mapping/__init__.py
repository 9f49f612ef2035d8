"""RGB-D mapping: voxel occupancy (``voxels``); the Gaussian surfel map, ROIs, scoring and metrics follow."""
