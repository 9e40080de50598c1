# Work around the ROS 2 PyPI wheels' exported CMake targets.
#
# The wheels' `<pkg>::<pkg>__rosidl_generator_py` (and a few other) imported targets carry include
# directories of the machine that built the wheels (/opt/python/cp311-cp311/...). CMake's generate step
# fails on an imported target whose INTERFACE_INCLUDE_DIRECTORIES do not exist. At the end of
# configuration, drop every absolute include directory that does not exist from every imported target
# of this directory. On a real ROS install every directory exists, so nothing is removed.

function(_pa10_drop_missing_include_dirs)
  get_property(_targets DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" PROPERTY IMPORTED_TARGETS)
  foreach(_t IN LISTS _targets)
    get_target_property(_type ${_t} TYPE)
    if(_type STREQUAL "INTERFACE_LIBRARY" OR NOT _type STREQUAL "")
      get_target_property(_dirs ${_t} INTERFACE_INCLUDE_DIRECTORIES)
      if(_dirs)
        set(_kept "")
        set(_changed FALSE)
        foreach(_d IN LISTS _dirs)
          if(IS_ABSOLUTE "${_d}" AND NOT _d MATCHES "\\$<" AND NOT EXISTS "${_d}")
            set(_changed TRUE)
          else()
            list(APPEND _kept "${_d}")
          endif()
        endforeach()
        if(_changed)
          set_property(TARGET ${_t} PROPERTY INTERFACE_INCLUDE_DIRECTORIES "${_kept}")
        endif()
      endif()
    endif()
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_CURRENT_SOURCE_DIR}" CALL _pa10_drop_missing_include_dirs)
