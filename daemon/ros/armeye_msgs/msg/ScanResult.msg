# armeyed's answer to a ScanRequest (topic /armeye/scan_result). ACCEPTED comes first, then one
# final status. The detections and the cloud of the request carry the same header.stamp.
uint8 OK=0
uint8 REJECTED=1
uint8 BUSY=2
uint8 FAILED=3
uint8 ABORTED=4
uint8 ACCEPTED=5

std_msgs/Header header
string request_id
uint8 mode
uint8 status
string message         # why, when status is not OK
string scan_path       # the saved scan folder on the robot, empty when none
uint32 handles         # detections published on /armeye/handles
uint32 objects         # objects published on /armeye/objects and /armeye/object_boxes
float64 queued_s
float64 acquisition_s
float64 reconstruction_s
float64 processing_s
float64 publication_s
float64 total_s
