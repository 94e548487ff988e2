# One camera-side's calibration: image <-> state plane (EPSG:2274, US survey feet).

int8 DIRECTION_EB=1
int8 DIRECTION_WB=-1

uint8 SOURCE_REFERENCE=0
uint8 SOURCE_STATIC=1
uint8 SOURCE_DYNAMIC=2
uint8 SOURCE_SIFT=3
uint8 SOURCE_ONLINE=4

string camera_id
int8 direction                        # DIRECTION_*: +1 EB, -1 WB (as in RoadwayBoxes)
float64[9] h                          # row-major 3x3, image (px) -> state plane (ft, z = 0)
float64[12] p                         # row-major 3x4, state plane (x, y, z, 1) -> image
builtin_interfaces/Time valid_from    # validity interval [valid_from, valid_until)
builtin_interfaces/Time valid_until   # zero = open-ended
uint8 source                          # SOURCE_*
bool valid                            # false if undefined (NaN in the calibration)
