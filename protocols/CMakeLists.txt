# armeye_protocols: pure codecs (bytes <-> meaning), tested byte for byte. No I/O.
armeye_library(armeye_protocols DEPS armeye_core)
