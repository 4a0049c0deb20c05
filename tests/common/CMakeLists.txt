roar_test(common_args_test CORE SOURCES args_test.cc DEPENDS roar::common)
roar_test(common_reliability_plot_test CORE SOURCES reliability_plot_test.cc DEPENDS roar::common PNG::PNG)
roar_test(common_registry_test CORE SOURCES registry_test.cc DEPENDS roar::common)
roar_test(common_command_test CORE SOURCES command_test.cc DEPENDS roar::common)
