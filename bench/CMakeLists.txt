# Benchmark programs: each prints its own figures next to the reference ones (ANCHORS.md).
add_executable(meshcap_deform_bench deform_bench.cc)
target_link_libraries(meshcap_deform_bench PRIVATE meshcap)
target_compile_definitions(meshcap_deform_bench PRIVATE MESHCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(meshcap_track_bench track_bench.cc)
target_link_libraries(meshcap_track_bench PRIVATE meshcap)
target_compile_definitions(meshcap_track_bench PRIVATE MESHCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(meshcap_silhouette_bench silhouette_bench.cc)
target_link_libraries(meshcap_silhouette_bench PRIVATE meshcap)
target_compile_definitions(meshcap_silhouette_bench PRIVATE MESHCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(meshcap_silhouette_iou silhouette_iou.cc)
target_link_libraries(meshcap_silhouette_iou PRIVATE meshcap)
target_compile_definitions(meshcap_silhouette_iou PRIVATE MESHCAP_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Inputs of a chosen size (resized, ping-pong extended, camera subsets) for the scaling runs.
add_library(meshcap_bench_inputs STATIC scaled_capture.cc)
target_link_libraries(meshcap_bench_inputs PUBLIC meshcap)
target_link_libraries(meshcap_track_bench PRIVATE meshcap_bench_inputs)
target_link_libraries(meshcap_silhouette_bench PRIVATE meshcap_bench_inputs)

add_executable(meshcap_bench_capture make_capture.cc)
target_link_libraries(meshcap_bench_capture PRIVATE meshcap_bench_inputs)
