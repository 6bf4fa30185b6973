# ddq_report: training curves (CSV), line plots and pictures of layouts and trajectories.
add_library(ddq_report STATIC plot.cc render.cc curves.cc)
target_include_directories(ddq_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ddq_report PUBLIC ddq_sim ddq_policy PRIVATE PkgConfig::CAIRO ddq_flags)
ddq_add_test(report_tests SOURCES plot_test.cc render_test.cc LIBS ddq_report)
