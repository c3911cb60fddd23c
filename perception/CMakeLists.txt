# armeye_perception: pure computation on images, depth, poses and parameters. No I/O.
# Files are prefixed by capability: depth_*, handle_*, segment_*, maxflow_*, features_*,
# oneclick_* (chapter 4), normals_*, ellipsoid_*, dml_*, bk2010_*.
armeye_library(armeye_perception
  DEPS armeye_core opencv_core opencv_imgproc opencv_calib3d opencv_video opencv_optflow
       opencv_ximgproc Eigen3::Eigen Threads::Threads
  TEST_DEPS armeye_io)
# The door fit's sums are vectorized by `omp simd` reductions (no OpenMP runtime is linked).
# Clang warns when it cannot honour one (it cannot under the sanitizers): not an error there.
set_source_files_properties(src/handle_steps.cpp PROPERTIES COMPILE_OPTIONS
  "-fopenmp-simd;$<$<CXX_COMPILER_ID:Clang>:-Wno-pass-failed>")
