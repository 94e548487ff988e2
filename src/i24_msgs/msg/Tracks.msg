# Vehicle tracks in roadway coordinates at one time step (struct of arrays), all in feet.
#
# header.stamp is the time the states refer to; header.frame_id is "roadway".

uint8 STATUS_TENTATIVE=0   # born, not yet confirmed
uint8 STATUS_CONFIRMED=1   # matched in this step
uint8 STATUS_LOST=2        # coasting on prediction, no match in this step

std_msgs/Header header
uint64[] ids
float64[] x              # back-bottom-center, ft along the median spline
float32[] y              # ft across: EB positive, WB negative
float32[] length         # ft
float32[] width          # ft
float32[] height         # ft
float32[] speed          # ft/s along x (signed in x, i.e. negative for WB traffic)
int8[] direction         # +1 eastbound, -1 westbound
uint8[] classes          # vehicle class index
float32[] confidences    # in [0, 1]
uint8[] status           # STATUS_*
