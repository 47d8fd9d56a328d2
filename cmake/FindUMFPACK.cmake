# FindUMFPACK: SuiteSparse's sparse LU (Debian libsuitesparse-dev ships no CMake config), for
# the Newton systems of the implicit one-stage methods (integrators/stage_newton.hpp).
#
# Defines UMFPACK_FOUND, UMFPACK_VERSION, UMFPACK_INCLUDE_DIR and the imported target
# UMFPACK::UMFPACK, which links libumfpack and suitesparseconfig (AMD, CHOLMOD and the BLAS
# come with libumfpack's own dependencies).
find_path(UMFPACK_INCLUDE_DIR umfpack.h PATH_SUFFIXES suitesparse)
find_library(UMFPACK_LIBRARY umfpack)
find_library(UMFPACK_SUITESPARSECONFIG_LIBRARY suitesparseconfig)
if(UMFPACK_INCLUDE_DIR AND EXISTS ${UMFPACK_INCLUDE_DIR}/umfpack.h)
  file(STRINGS ${UMFPACK_INCLUDE_DIR}/umfpack.h _umfpack_version
       REGEX "#define UMFPACK_(MAIN|SUB|SUBSUB)_VERSION [0-9]+")
  string(REGEX REPLACE ".*MAIN_VERSION ([0-9]+).*" "\\1" _major "${_umfpack_version}")
  string(REGEX REPLACE ".*SUB_VERSION ([0-9]+).*SUBSUB.*" "\\1" _minor "${_umfpack_version}")
  string(REGEX REPLACE ".*SUBSUB_VERSION ([0-9]+).*" "\\1" _patch "${_umfpack_version}")
  set(UMFPACK_VERSION "${_major}.${_minor}.${_patch}")
  unset(_umfpack_version)
  unset(_major)
  unset(_minor)
  unset(_patch)
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(UMFPACK
  REQUIRED_VARS UMFPACK_LIBRARY UMFPACK_SUITESPARSECONFIG_LIBRARY UMFPACK_INCLUDE_DIR
  VERSION_VAR UMFPACK_VERSION)
if(UMFPACK_FOUND AND NOT TARGET UMFPACK::UMFPACK)
  add_library(UMFPACK::UMFPACK UNKNOWN IMPORTED)
  set_target_properties(UMFPACK::UMFPACK PROPERTIES
    IMPORTED_LOCATION ${UMFPACK_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${UMFPACK_INCLUDE_DIR}
    INTERFACE_LINK_LIBRARIES ${UMFPACK_SUITESPARSECONFIG_LIBRARY})
endif()
mark_as_advanced(UMFPACK_INCLUDE_DIR UMFPACK_LIBRARY UMFPACK_SUITESPARSECONFIG_LIBRARY)
