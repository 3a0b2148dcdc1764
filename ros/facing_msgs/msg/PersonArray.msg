# Every person Facing sees in one camera frame.

# The image's own header: its stamp, exactly, and its frame (the camera's optical frame, in which
# the boxes are).
std_msgs/Header header
# The frame the persons' poses are in: the robot's base frame (REP-120's base_footprint by default).
string pose_frame_id
Person[] persons
