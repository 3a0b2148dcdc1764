# One person Facing sees in a camera frame. Angles in radians (REP-103); theta follows Facing's
# convention (docs/orientation.md): 0 when the person faces the camera, counter-clockwise seen
# from above, so pi/2 faces image-right and pi shows the back.

# The person's track over the stream: the same id while Facing follows the same person.
int32 track_id

# The person's box in the image, pixels of the frame (x, y of the top-left corner).
float64 box_x
float64 box_y
float64 box_width
float64 box_height

# The orientation class k (0..7): theta in [k*pi/4 - pi/8, k*pi/4 + pi/8).
uint8 orientation_class
# The continuous orientation theta, radians in [0, 2*pi).
float64 theta
# Each class's probability, class 0 first; they sum to 1.
float64[8] probabilities
# The largest of the probabilities.
float64 confidence
# What the answer weighs: "net", "keypoints", "landmarks".
string[] sources

# Whether pose holds a floor position (a camera model is known and the feet are below the horizon).
bool has_pose
# On the floor in PersonArray.pose_frame_id (the robot's base frame): position, and yaw where the
# person faces.
geometry_msgs/Pose pose
