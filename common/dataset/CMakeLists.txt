# Demonstration datasets (HDF5, robomimic layout). A separate library so that
# the learner does not depend on HDF5.
find_package(HDF5 REQUIRED COMPONENTS C)
add_library(dehp_dataset demo_file.cc)
add_library(dehp::dataset ALIAS dehp_dataset)
set_target_properties(dehp_dataset PROPERTIES EXPORT_NAME dataset)
target_compile_options(dehp_dataset PRIVATE ${DEHP_WARNINGS})
target_include_directories(dehp_dataset PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(dehp_dataset PUBLIC dehp_common PRIVATE ${HDF5_C_LIBRARIES})
install(TARGETS dehp_dataset EXPORT dehpTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
        LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
