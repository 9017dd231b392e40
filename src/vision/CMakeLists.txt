# Vision: ORB keyframes, BoW vocabulary and database, stereo / RGB-D 3D points, geometric
# verification. OpenCV and opengv stay private (public headers use plain types and Eigen).
chorus_add_library(vision
  SOURCES
    types.cpp
    image.cpp
    orb.cpp
    vocabulary.cpp
    vocabulary_io.cpp
    vocabulary_train.cpp
    dbow2_import.cpp
    dbow2_export.cpp
    database.cpp
    camera.cpp
    stereo.cpp
    keyframe.cpp
    keyframe_builder.cpp
    matching.cpp
    verification.cpp
    euroc.cpp
    place_recognition.cpp
    pr_eval.cpp
  DEPS chorus::common chorus::geometry chorus::graph Eigen3::Eigen
  PRIVATE_DEPS ${OpenCV_LIBS} opengv ZLIB::ZLIB)

chorus_add_test(test_vision
  SOURCES
    tests/vocabulary_test.cpp
    tests/database_test.cpp
    tests/keyframe_test.cpp
    tests/features_test.cpp
    tests/verification_test.cpp
    tests/place_recognition_test.cpp
  DEPS chorus::vision chorus::geometry ZLIB::ZLIB)
