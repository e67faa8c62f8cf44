# Included via -DCMAKE_PROJECT_INCLUDE when building msg_schemas against the
# ROS 2 PyPI wheels. Their exported *_rosidl_generator_py targets name the
# Python include and site-packages directories of the machine that built the wheels
# (/opt/python/cp311-cp311/...: Python.h, numpy's headers), which does not exist here and
# makes CMake's generate step fail. At the end of configuration, swap those paths
# for this interpreter's include and site-packages directories on every imported target; nothing
# inside the installed wheels is edited.
#
# Included before project(), so nothing has set Python3_EXECUTABLE yet when colcon runs
# it: take the one given, else the active virtual environment's, else the python3 on PATH.
if(NOT Python3_EXECUTABLE)
  if(DEFINED ENV{VIRTUAL_ENV} AND EXISTS "$ENV{VIRTUAL_ENV}/bin/python3")
    set(Python3_EXECUTABLE "$ENV{VIRTUAL_ENV}/bin/python3" CACHE FILEPATH "Python 3 interpreter")
  else()
    find_program(Python3_EXECUTABLE NAMES python3 python REQUIRED)
  endif()
endif()
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['include'])"
  OUTPUT_VARIABLE _cov_python_include
  OUTPUT_STRIP_TRAILING_WHITESPACE
  COMMAND_ERROR_IS_FATAL ANY)
execute_process(
  COMMAND "${Python3_EXECUTABLE}" -c "import sysconfig; print(sysconfig.get_paths()['purelib'])"
  OUTPUT_VARIABLE _cov_site_packages
  OUTPUT_STRIP_TRAILING_WHITESPACE
  COMMAND_ERROR_IS_FATAL ANY)

function(_cov_fix_wheel_python_include)
  get_directory_property(_targets DIRECTORY "${CMAKE_SOURCE_DIR}" IMPORTED_TARGETS)
  foreach(_target IN LISTS _targets)
    get_target_property(_dirs ${_target} INTERFACE_INCLUDE_DIRECTORIES)
    if(_dirs AND "${_dirs}" MATCHES "/opt/python/")
      list(TRANSFORM _dirs REPLACE "^/opt/python/[^/]+/include/python[0-9.]+$" "${_cov_python_include}")
      list(TRANSFORM _dirs REPLACE "^/opt/python/[^/]+/lib/python[0-9.]+/site-packages" "${_cov_site_packages}")
      set_target_properties(${_target} PROPERTIES INTERFACE_INCLUDE_DIRECTORIES "${_dirs}")
    endif()
  endforeach()
endfunction()

cmake_language(DEFER DIRECTORY "${CMAKE_SOURCE_DIR}" CALL _cov_fix_wheel_python_include)
