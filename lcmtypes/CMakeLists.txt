# Generates the deformservo LCM types at build time (nothing generated is committed):
#   C++ (--cpp-std c++11)  build/lcmtypes/cpp/deformservo/*.hpp   target deformservo::lcmtypes
#   Python                 build/lcmtypes/python/deformservo/*.py  target deformservo_lcmtypes_py
#   Java, as a jar         build/lcmtypes/deformservo_lcmtypes.jar (for lcm-spy), when a JDK
#                          and Debian's lcm.jar are present      target deformservo_lcmtypes_jar

file(GLOB DEFORMSERVO_LCM_FILES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT DEFORMSERVO_LCM_FILES)
set(_gen ${CMAKE_CURRENT_BINARY_DIR})

set(_cpp_headers "")
set(_py_files ${_gen}/python/deformservo/__init__.py)
set(_java_files "")
foreach(_lcm IN LISTS DEFORMSERVO_LCM_FILES)
  get_filename_component(_type ${_lcm} NAME_WE)
  list(APPEND _cpp_headers ${_gen}/cpp/deformservo/${_type}.hpp)
  list(APPEND _py_files ${_gen}/python/deformservo/${_type}.py)
  list(APPEND _java_files ${_gen}/java/deformservo/${_type}.java)
endforeach()

add_custom_command(
  OUTPUT ${_cpp_headers}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${_gen}/cpp
  COMMAND ${LCM_GEN_EXECUTABLE} --cpp --cpp-std c++11 --cpp-hpath ${_gen}/cpp
          ${DEFORMSERVO_LCM_FILES}
  DEPENDS ${DEFORMSERVO_LCM_FILES}
  COMMENT "lcm-gen: C++ types"
  VERBATIM)
add_custom_target(deformservo_lcmtypes_cpp DEPENDS ${_cpp_headers})

# Header-only: generated code is included as SYSTEM so that our warning flags do not apply.
add_library(deformservo_lcmtypes INTERFACE)
add_library(deformservo::lcmtypes ALIAS deformservo_lcmtypes)
target_include_directories(deformservo_lcmtypes SYSTEM INTERFACE ${_gen}/cpp)
target_link_libraries(deformservo_lcmtypes INTERFACE PkgConfig::LCM)
add_dependencies(deformservo_lcmtypes deformservo_lcmtypes_cpp)

add_custom_command(
  OUTPUT ${_py_files}
  COMMAND ${CMAKE_COMMAND} -E rm -rf ${_gen}/python
  COMMAND ${LCM_GEN_EXECUTABLE} --python --ppath ${_gen}/python ${DEFORMSERVO_LCM_FILES}
  DEPENDS ${DEFORMSERVO_LCM_FILES}
  COMMENT "lcm-gen: Python types"
  VERBATIM)
add_custom_target(deformservo_lcmtypes_py ALL DEPENDS ${_py_files})
set(DEFORMSERVO_LCMTYPES_PYTHONPATH ${_gen}/python PARENT_SCOPE)

find_package(Java COMPONENTS Development)
find_file(LCM_JAR lcm.jar PATHS /usr/share/java /usr/local/share/java NO_DEFAULT_PATH)
if(Java_FOUND AND LCM_JAR)
  include(UseJava)
  set(_jar ${_gen}/deformservo_lcmtypes.jar)
  add_custom_command(
    OUTPUT ${_jar}
    COMMAND ${CMAKE_COMMAND} -E rm -rf ${_gen}/java ${_gen}/classes
    COMMAND ${LCM_GEN_EXECUTABLE} --java --jpath ${_gen}/java ${DEFORMSERVO_LCM_FILES}
    COMMAND ${Java_JAVAC_EXECUTABLE} -nowarn -encoding UTF-8 -cp ${LCM_JAR}
            -d ${_gen}/classes ${_java_files}
    COMMAND ${Java_JAR_EXECUTABLE} cf ${_jar} -C ${_gen}/classes .
    DEPENDS ${DEFORMSERVO_LCM_FILES}
    COMMENT "lcm-gen: Java types -> deformservo_lcmtypes.jar"
    VERBATIM)
  add_custom_target(deformservo_lcmtypes_jar ALL DEPENDS ${_jar})
  set(DEFORMSERVO_LCMTYPES_JAR ${_jar} PARENT_SCOPE)
else()
  message(STATUS "deformservo: no JDK or lcm.jar; the Java types for lcm-spy are not built "
                 "(tools/install-deps.sh installs default-jdk-headless and liblcm-java)")
endif()
