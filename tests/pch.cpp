// The source of tests/CMakeLists.txt's cdpr_test_pch: the target exists for its precompiled header.
