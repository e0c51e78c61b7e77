"""The map and its configuration space: occupancy grids and their loaders (ROS
map_server, MovingAI, MobileSim, images, arrays), the C-space of a disc, and its
on-disk cache."""
