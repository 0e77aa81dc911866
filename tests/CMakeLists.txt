# Integration and end-to-end replay tests (module tests live in modules/<name>/test/).
add_library(maploc_catch_main STATIC catch_main.cpp)
target_link_libraries(maploc_catch_main PUBLIC Catch2::Catch2)
