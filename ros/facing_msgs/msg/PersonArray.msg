# Every person Facing sees in one camera frame.

# The image's own header: its stamp, exactly, and its frame (the camera's optical frame, in which
# the boxes are).
std_msgs/Header header
# The frame the persons' poses are in: the robot's base frame (REP-120's base_footprint by default).
string pose_frame_id
# How the frame's view was taken (image.view of the REST and stream answers): "given" (the camera
# model), "estimated" (from the people, over the stream's last frames) or "assumed" (eye level).
string view_source
# Whether the frame was read as seen from above (a camera 2.5 m up or higher).
bool view_elevated
# The camera's height above the floor in metres, given or estimated; NaN where assumed.
float64 camera_height
Person[] persons
