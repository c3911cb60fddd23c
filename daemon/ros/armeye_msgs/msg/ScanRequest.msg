# A scan request to armeyed (topic /armeye/scan_request).
uint8 DOOR_HANDLE=0
uint8 OBJECTS=1
uint8 OBJECT_AT_PIXEL=2
uint8 RECOVER=3

std_msgs/Header header
string request_id      # chosen by the client, echoed in ScanResult
uint8 mode
int32 seed_u           # reference-view pixel column (OBJECT_AT_PIXEL)
int32 seed_v           # reference-view pixel row
