# The installed CMake package: which headers are installed, and which packages
# odestudyConfig.cmake must find for a consumer.
#
# Dependencies. A consumer of odestudy::core needs every package whose imported targets appear
# in the exported link interface: PUBLIC dependencies, and, because the library is static, the
# PRIVATE ones too (CMake exports them as $<LINK_ONLY:...>: the consumer's link needs them, its
# compile does not). A dependency enters the build through odestudy_find_package(), which calls
# find_package() and remembers its arguments and the imported targets it made. At the end of
# configuration odestudy_write_package_config() reads the link interface of the exported
# targets and writes one find_dependency() per package that a target there comes from, with
# the build's own arguments (version, components): optional packages (OpenMP, Boost) appear
# only when the build found and linked them. A target in the interface that no recorded
# package made stops the configuration with a message saying what to do.
#
# What stays out of the package's dependencies:
#   - a private dependency linked as $<BUILD_INTERFACE:...>: the right form for a header-only
#     one whose target links nothing (nlohmann_json, Boost::headers for odeint); a consumer
#     then need not have it installed;
#   - any private dependency of a shared build (BUILD_SHARED_LIBS=ON): the shared library
#     carries its own.
# A header-only library whose target links libraries (CGAL::CGAL links GMP and MPFR) stays a
# plain PRIVATE dependency: the static library's consumers must link those.

include(CMakePackageConfigHelpers)

# find_package(<name> ...) that the package config repeats for consumers when the exported
# targets need it. REQUIRED and QUIET are not repeated: find_dependency forwards the
# consumer's own. A Find module of this project (cmake/Find<name>.cmake) is installed with the
# package. A macro, so that <name>_FOUND and the other results reach the caller.
macro(odestudy_find_package _odestudy_name)
  get_directory_property(_odestudy_before IMPORTED_TARGETS)
  find_package(${_odestudy_name} ${ARGN})
  get_directory_property(_odestudy_after IMPORTED_TARGETS)
  _odestudy_record_package(${_odestudy_name} "${_odestudy_before}" "${_odestudy_after}" ${ARGN})
endmacro()

function(_odestudy_record_package name before after)
  set(args ${name} ${ARGN})
  list(REMOVE_ITEM args REQUIRED QUIET)
  list(JOIN args " " args)
  set_property(GLOBAL APPEND PROPERTY ODESTUDY_PACKAGES ${name})
  set(call "find_dependency(${args})")
  if(${name}_VERSION)
    string(APPEND call "  # the build found ${${name}_VERSION}")
  endif()
  set_property(GLOBAL PROPERTY ODESTUDY_PACKAGE_CALL_${name} "${call}")
  if(EXISTS ${PROJECT_SOURCE_DIR}/cmake/Find${name}.cmake)
    set_property(GLOBAL APPEND PROPERTY ODESTUDY_PACKAGE_MODULES
                 ${PROJECT_SOURCE_DIR}/cmake/Find${name}.cmake)
  endif()
  foreach(target IN LISTS after)
    if(NOT target IN_LIST before)
      set_property(GLOBAL PROPERTY ODESTUDY_TARGET_PACKAGE_${target} ${name})
    endif()
  endforeach()
endfunction()

# The package a target of the link interface comes from: the recorded package named like the
# target's namespace (OpenMP::OpenMP_CXX, even when SUNDIALS' config found OpenMP first), else
# the recorded find_package() call that made the target. Empty when none did.
function(_odestudy_package_of target out)
  get_property(packages GLOBAL PROPERTY ODESTUDY_PACKAGES)
  string(REGEX REPLACE "::.*" "" namespace "${target}")
  if(target MATCHES "::" AND namespace IN_LIST packages)
    set(${out} ${namespace} PARENT_SCOPE)
  else()
    get_property(package GLOBAL PROPERTY ODESTUDY_TARGET_PACKAGE_${target})
    set(${out} "${package}" PARENT_SCOPE)
  endif()
endfunction()

# The installed headers: every .hpp of the library folders but those listed in
# ODESTUDY_PRIVATE_HEADERS (paths relative to the source tree), installed as
# include/odestudy/<folder>/.... The consumer test (tests/consumer) compiles each installed
# header on its own against the installed package and fails when one includes a header that
# is neither odestudy's, nor a public dependency's, nor the standard library's.
function(odestudy_install_headers)
  set(headers "")
  foreach(folder IN LISTS ODESTUDY_LIBRARY_FOLDERS)
    file(GLOB_RECURSE found CONFIGURE_DEPENDS RELATIVE ${PROJECT_SOURCE_DIR}
         ${PROJECT_SOURCE_DIR}/${folder}/*.hpp)
    list(APPEND headers ${found})
  endforeach()
  foreach(private IN LISTS ODESTUDY_PRIVATE_HEADERS)
    if(NOT private IN_LIST headers)
      message(WARNING "ODESTUDY_PRIVATE_HEADERS names ${private}, which is no header of the "
                      "library folders (${ODESTUDY_LIBRARY_FOLDERS}): renamed or removed? "
                      "Update the list in CMakeLists.txt.")
    endif()
  endforeach()
  list(REMOVE_ITEM headers ${ODESTUDY_PRIVATE_HEADERS})
  foreach(header IN LISTS headers)
    get_filename_component(dir ${header} DIRECTORY)
    install(FILES ${PROJECT_SOURCE_DIR}/${header}
            DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/odestudy/${dir})
  endforeach()
endfunction()

# Writes odestudyConfig.cmake and odestudyConfigVersion.cmake into the build tree and installs
# them. Runs deferred, at the end of the top-level CMakeLists.txt, so that every
# target_link_libraries() of the exported targets has been seen.
function(odestudy_write_package_config)
  set(queue ${ODESTUDY_EXPORTED_TARGETS})
  set(seen "")
  set(needed "")
  while(queue)
    list(POP_FRONT queue target)
    if(target IN_LIST seen)
      continue()
    endif()
    list(APPEND seen ${target})
    get_target_property(interface ${target} INTERFACE_LINK_LIBRARIES)
    if(NOT interface)
      continue()
    endif()
    # What the build alone uses is not exported; every other name that is a target counts,
    # namespaced or not, inside $<LINK_ONLY:...> or not.
    string(REGEX REPLACE "\\$<BUILD_INTERFACE:[^>]*>" "" interface "${interface}")
    string(REGEX MATCHALL "[A-Za-z0-9_.+-]+(::[A-Za-z0-9_.+-]+)?" names "${interface}")
    list(REMOVE_DUPLICATES names)
    foreach(name IN LISTS names)
      if(NOT TARGET ${name})
        continue()  # a flag, a path, a genex keyword; CMake reports a missing X::Y itself
      endif()
      get_target_property(real ${name} ALIASED_TARGET)
      if(NOT real)
        set(real ${name})
      endif()
      get_target_property(imported ${real} IMPORTED)
      if(NOT imported)
        list(APPEND queue ${real})  # a target of this project: exported too
        continue()
      endif()
      # The export names the aliased target (CGAL::CGAL is written as CGAL); the package is
      # the one the alias's namespace or the target names.
      _odestudy_package_of(${name} package)
      if(NOT package)
        _odestudy_package_of(${real} package)
      endif()
      if(NOT package)
        message(FATAL_ERROR
          "${target} links ${name}, and its consumers need it (the static library's "
          "dependencies are part of its exported link interface), but no "
          "odestudy_find_package() call made it. Find its package with "
          "odestudy_find_package(<Package> <version> ...) instead of find_package(), or, if "
          "it is header-only and links nothing, link it as $<BUILD_INTERFACE:${name}> "
          "(see cmake/odestudy_package.cmake and the README, \"Adding a dependency\").")
      endif()
      list(APPEND needed ${package})
    endforeach()
  endwhile()

  # In the order the build found them, one line each.
  get_property(packages GLOBAL PROPERTY ODESTUDY_PACKAGES)
  set(ODESTUDY_FIND_DEPENDENCIES "")
  foreach(package IN LISTS packages)
    if(package IN_LIST needed)
      get_property(call GLOBAL PROPERTY ODESTUDY_PACKAGE_CALL_${package})
      string(APPEND ODESTUDY_FIND_DEPENDENCIES "${call}\n")
      list(REMOVE_ITEM needed ${package})  # once, even if found twice
    endif()
  endforeach()
  get_property(modules GLOBAL PROPERTY ODESTUDY_PACKAGE_MODULES)
  set(ODESTUDY_PACKAGE_MODULES "${modules}")

  set(destination ${CMAKE_INSTALL_LIBDIR}/cmake/odestudy)
  configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/odestudyConfig.cmake.in
    ${PROJECT_BINARY_DIR}/odestudyConfig.cmake INSTALL_DESTINATION ${destination})
  # Before 1.0 a new minor version may change the interface: 0.2 accepts 0.2.x only.
  write_basic_package_version_file(${PROJECT_BINARY_DIR}/odestudyConfigVersion.cmake
    VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
  install(FILES ${PROJECT_BINARY_DIR}/odestudyConfig.cmake
                ${PROJECT_BINARY_DIR}/odestudyConfigVersion.cmake ${modules}
          DESTINATION ${destination})
endfunction()
