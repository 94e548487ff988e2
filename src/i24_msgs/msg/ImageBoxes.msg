# 3D vehicle boxes detected in one camera frame, in pixels (struct of arrays).
#
# header.stamp is the capture time of the frame; header.frame_id is the camera id.
# N boxes; every array below has N entries per box (corners: 16 per box).
#
# corners: N x 16 float32, row-major. Box i holds 8 corners, each (x = column, y = row) in
# pixels, in this order (the seed's names; b/f = back/front, b/t = bottom/top, l/r = left/right
# seen in the direction of travel):
#   0 fbr, 1 fbl, 2 bbr, 3 bbl, 4 ftr, 5 ftl, 6 btr, 7 btl
# i.e. corners[i] = [fbr_x, fbr_y, fbl_x, fbl_y, bbr_x, bbr_y, bbl_x, bbl_y,
#                    ftr_x, ftr_y, ftl_x, ftl_y, btr_x, btr_y, btl_x, btl_y].

std_msgs/Header header
string camera_id
float32[] corners
uint8[] classes          # vehicle class index (i24_msgs_py.classes.VehicleClass)
float32[] confidences    # detector confidence in [0, 1]
