# The full profile: every node at its defaults, the paper's setting (512x512 frames, 128x128 surfel
# training with 3 Adam steps, 32x32 scoring). Launch files give each node the profile file named by
# their `profile` argument; this one changes nothing. The defaults live in each node's parameter table
# (`NODE --help`, docs/nodes/).
{}
