# The OMPL side of scripts/bench.py: OMPL's own planners in C++ on gaplan's C-space bitmap.
#   apt-get install libompl-dev cmake g++
#   cmake -S bench/ompl_grid -B bench/ompl_grid/build -DCMAKE_BUILD_TYPE=Release && cmake --build bench/ompl_grid/build
# scripts/bench.py does both itself when the binary is missing or older than the source.
cmake_minimum_required(VERSION 3.16)
project(ompl_grid CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
find_package(ompl REQUIRED)
add_executable(ompl_grid ompl_grid.cpp)
target_include_directories(ompl_grid PRIVATE ${OMPL_INCLUDE_DIRS})
target_link_libraries(ompl_grid PRIVATE ${OMPL_LIBRARIES})
