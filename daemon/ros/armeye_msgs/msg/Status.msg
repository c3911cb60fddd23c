# armeyed's health (topic /armeye/status), periodic and on every change.
uint8 UNCONFIGURED=0
uint8 INACTIVE=1
uint8 ACTIVE=2
uint8 ERROR=3
uint8 FINALIZED=4

std_msgs/Header header
uint8 state
string state_label
string fault                   # the fault behind ERROR, empty otherwise
bool busy
string current_request_id
uint32 queue_length
uint32 requests_received
uint32 requests_succeeded
uint32 requests_failed
uint32 requests_rejected
uint32 scans_saved
uint32 scans_pruned
uint32 faults
float64 last_acquisition_s
float64 last_reconstruction_s
float64 last_processing_s
float64 last_total_s
float64 control_period_max_s   # longest control-loop period over the last status interval
float64 uptime_s
