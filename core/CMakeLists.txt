# armeye_core: the shared vocabulary (scans, cameras, clouds, boxes) and pure geometry. No I/O.
armeye_library(armeye_core DEPS opencv_core opencv_imgproc opencv_calib3d Eigen3::Eigen)
