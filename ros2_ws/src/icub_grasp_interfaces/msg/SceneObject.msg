# One object for the simulator's scene.
uint8 BOX=0
uint8 OCTAGONAL_PRISM=1
uint8 MESH=2

# Unique name; also the name in /sim/object_poses.
string id
uint8 shape
# BOX: full extents along the object's x, y, z (m).
# OCTAGONAL_PRISM: x = width across flats (m), z = height (m), y ignored.
# MESH: ignored (the mesh file's own size in metres is used).
geometry_msgs/Vector3 size
# MESH: an STL, OBJ or PLY file in metres.
string mesh_path
# Pose of the object frame (its centre) in the world frame.
geometry_msgs/Pose pose
# kg; 0 means density 500 kg/m^3 (wood).
float64 mass
# Sliding friction coefficient; 0 means the model default.
float64 friction
