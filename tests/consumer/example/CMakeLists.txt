cmake_minimum_required(VERSION 3.25)
project(spring_rk4 LANGUAGES CXX)

find_package(odestudy 0.2 REQUIRED)

add_executable(spring_rk4 main.cpp)
target_link_libraries(spring_rk4 PRIVATE odestudy::core)
