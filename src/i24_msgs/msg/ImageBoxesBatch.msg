# Several camera frames' 3D image boxes in one message: what a detector process covering
# several cameras (a multi-camera replay) sends instead of one ImageBoxes per camera frame.
# The per-camera ImageBoxes topics stay the graph's default interface.
#
# header.stamp is when the batch was sent; F frames, N boxes in all.  Frame k holds
# counts[k] boxes, taken by camera_ids[k] at stamps[k]; its boxes follow frame k-1's in
# corners (16 per box, ImageBoxes' corner order), classes and confidences.

std_msgs/Header header
string[] camera_ids                 # F
builtin_interfaces/Time[] stamps    # F capture times
uint32[] counts                     # F boxes per frame
float32[] corners                   # 16 N px
uint8[] classes                     # N vehicle class index
float32[] confidences               # N in [0, 1]
