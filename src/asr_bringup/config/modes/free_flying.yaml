# The free-flying mode: the camera moves anywhere in free space, as in the paper's simulation. Every node
# keeps its defaults; launch files give each node the mode file named by their `mode` argument.
{}
