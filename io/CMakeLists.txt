# armeye_io: scan folders (armeye-scan/1), depth PNGs, PLY clouds, JSON for boxes, images for people,
# parameter files of the perception methods (hence armeye_perception, for their types).
armeye_library(armeye_io DEPS armeye_core armeye_perception nlohmann_json::nlohmann_json opencv_imgcodecs
               PRIVATE_DEPS yaml-cpp)
