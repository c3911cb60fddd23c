# armeye_io: scan folders (armeye-scan/1), depth PNGs, PLY clouds, JSON for boxes, images for people.
armeye_library(armeye_io DEPS armeye_core nlohmann_json::nlohmann_json opencv_imgcodecs
               PRIVATE_DEPS yaml-cpp)
