# Vehicle boxes in curvilinear roadway coordinates (struct of arrays), all in feet.
#
# header.stamp is the capture time; header.frame_id is "roadway".
# A box's reference point is its back-bottom-center: it spans x .. x + length * direction
# along the road and y - width/2 .. y + width/2 across it.
# camera_ids names the source camera of each box (one entry per box; "" if fused).

std_msgs/Header header
string[] camera_ids
float64[] x              # ft along the median spline
float32[] y              # ft across: EB positive, WB negative
float32[] length         # ft
float32[] width          # ft
float32[] height         # ft
int8[] direction         # +1 eastbound, -1 westbound
uint8[] classes          # vehicle class index
float32[] confidences    # in [0, 1]
