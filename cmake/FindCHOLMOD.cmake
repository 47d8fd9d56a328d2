# FindCHOLMOD: SuiteSparse's sparse Cholesky (Debian libsuitesparse-dev ships no CMake config).
#
# Defines CHOLMOD_FOUND, CHOLMOD_VERSION, CHOLMOD_INCLUDE_DIR and the imported target
# CHOLMOD::CHOLMOD, which links libcholmod and the SuiteSparse libraries it calls
# (suitesparseconfig; amd, camd, colamd and ccolamd for its orderings; the BLAS and LAPACK
# of its supernodal factorization come with libcholmod's own dependencies, so the BLAS is the
# one the system selects: OpenBLAS when scripts/setup-deps.sh has installed it).
find_path(CHOLMOD_INCLUDE_DIR cholmod.h PATH_SUFFIXES suitesparse)
find_library(CHOLMOD_LIBRARY cholmod)
find_library(CHOLMOD_SUITESPARSECONFIG_LIBRARY suitesparseconfig)
if(CHOLMOD_INCLUDE_DIR AND EXISTS ${CHOLMOD_INCLUDE_DIR}/cholmod_core.h)
  file(STRINGS ${CHOLMOD_INCLUDE_DIR}/cholmod_core.h _cholmod_version
       REGEX "#define CHOLMOD_(MAIN|SUB|SUBSUB)_VERSION [0-9]+")
  string(REGEX REPLACE ".*MAIN_VERSION ([0-9]+).*" "\\1" _major "${_cholmod_version}")
  string(REGEX REPLACE ".*SUB_VERSION ([0-9]+).*SUBSUB.*" "\\1" _minor "${_cholmod_version}")
  string(REGEX REPLACE ".*SUBSUB_VERSION ([0-9]+).*" "\\1" _patch "${_cholmod_version}")
  set(CHOLMOD_VERSION "${_major}.${_minor}.${_patch}")
  unset(_cholmod_version)
  unset(_major)
  unset(_minor)
  unset(_patch)
endif()
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(CHOLMOD
  REQUIRED_VARS CHOLMOD_LIBRARY CHOLMOD_SUITESPARSECONFIG_LIBRARY CHOLMOD_INCLUDE_DIR
  VERSION_VAR CHOLMOD_VERSION)
if(CHOLMOD_FOUND AND NOT TARGET CHOLMOD::CHOLMOD)
  add_library(CHOLMOD::CHOLMOD UNKNOWN IMPORTED)
  set_target_properties(CHOLMOD::CHOLMOD PROPERTIES
    IMPORTED_LOCATION ${CHOLMOD_LIBRARY}
    INTERFACE_INCLUDE_DIRECTORIES ${CHOLMOD_INCLUDE_DIR}
    INTERFACE_LINK_LIBRARIES ${CHOLMOD_SUITESPARSECONFIG_LIBRARY})
endif()
mark_as_advanced(CHOLMOD_INCLUDE_DIR CHOLMOD_LIBRARY CHOLMOD_SUITESPARSECONFIG_LIBRARY)
