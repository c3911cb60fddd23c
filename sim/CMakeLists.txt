# armeye_sim: the simulated world (scene files, renderer with ground truth).
armeye_library(armeye_sim
  DEPS armeye_core opencv_core opencv_imgproc Eigen3::Eigen Threads::Threads
  PRIVATE_DEPS yaml-cpp
  TEST_DEPS armeye_io)
