roar_test(common_args_test SOURCES args_test.cc DEPENDS roar::common)
roar_test(common_reliability_plot_test SOURCES reliability_plot_test.cc DEPENDS roar::common PNG::PNG)
roar_test(common_registry_test SOURCES registry_test.cc DEPENDS roar::common)
roar_test(common_command_test SOURCES command_test.cc DEPENDS roar::common)
