roar_test(common_args_test SOURCES args_test.cc DEPENDS roar::common)
