# CMAKE_PROJECT_INCLUDE of scripts/build-msgs.sh (runs right after project()).
#
# The PyPI ROS 2 wheels export CMake targets (`<pkg>::<pkg>__rosidl_generator_py`) whose
# INTERFACE_INCLUDE_DIRECTORIES name the wheel builder's Python and numpy headers
# (/opt/python/cp311-cp311/include/python3.11, .../site-packages/numpy/_core/include), which do not
# exist here; CMake's generate step refuses such targets. At the end of the top-level directory
# (after every find_package), each imported target's missing Python / numpy include folder is
# replaced by this machine's (FindPython3's Python3_INCLUDE_DIRS and Python3_NumPy_INCLUDE_DIRS).
function(_reindiffuse_fix_wheel_includes)
  find_package(Python3 REQUIRED COMPONENTS Interpreter Development.Module NumPy)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  foreach(_t IN LISTS _targets)
    get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
    if(NOT _dirs)
      continue()
    endif()
    set(_fixed "")
    set(_changed FALSE)
    foreach(_d IN LISTS _dirs)
      if(NOT _d MATCHES "^\\$<" AND NOT EXISTS "${_d}")
        if(_d MATCHES "/numpy/(_core/)?include$")
          set(_d "${Python3_NumPy_INCLUDE_DIRS}")
          set(_changed TRUE)
        elseif(_d MATCHES "/include/python3\\.[0-9]+$")
          set(_d "${Python3_INCLUDE_DIRS}")
          set(_changed TRUE)
        endif()
      endif()
      list(APPEND _fixed "${_d}")
    endforeach()
    if(_changed)
      message(STATUS "ros-wheels-fixup: ${_t}: Python/numpy include folders set to this machine's")
      set_target_properties(${_t} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_fixed}")
    endif()
  endforeach()
endfunction()
cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _reindiffuse_fix_wheel_includes)
