# Fails if any core header or source includes a header of ViSP, Bullet, OpenCV, LCM or yaml-cpp.
file(GLOB_RECURSE files
  ${ROOT}/src/core/*.cpp ${ROOT}/src/core/*.hpp
  ${ROOT}/include/deformservo/core/*.hpp ${ROOT}/include/deformservo/model/*.hpp
  ${ROOT}/include/deformservo/features/*.hpp ${ROOT}/include/deformservo/estimation/*.hpp
  ${ROOT}/include/deformservo/control/*.hpp ${ROOT}/include/deformservo/servo/*.hpp)
list(LENGTH files n)
if(n LESS 20)
  message(FATAL_ERROR "expected the core's files, found only ${n}")
endif()
set(bad "")
foreach(f IN LISTS files)
  file(STRINGS ${f} lines REGEX "^[ \t]*#[ \t]*include")
  foreach(l IN LISTS lines)
    if(l MATCHES "visp|vp[A-Z]|btBullet|Bullet|BulletSoftBody|opencv|lcm/|yaml-cpp|LinearMath")
      list(APPEND bad "${f}: ${l}")
    endif()
  endforeach()
endforeach()
if(bad)
  string(REPLACE ";" "\n" bad "${bad}")
  message(FATAL_ERROR "the core includes a non-Eigen dependency:\n${bad}")
endif()
message(STATUS "core: ${n} files include only Eigen and the standard library")
