# Compile settings for deformservo's own targets: strict warnings (errors by default) and the
# optional sanitizer build. Third-party headers come in as SYSTEM includes and stay quiet.

# Full -g debug info of Eigen-heavy code is ~150 MB per linked program and ~9 GB for the normal
# and sanitizer trees together; line tables (-g1) keep file:line in stack traces, sanitizer
# reports and profiles at a tenth of that. The later -g1 overrides the build type's -g.
if(NOT DEFORMSERVO_DEBUG_INFO MATCHES "^(lines|full)$")
  message(FATAL_ERROR "DEFORMSERVO_DEBUG_INFO is '${DEFORMSERVO_DEBUG_INFO}'; expected lines or full")
endif()
if(DEFORMSERVO_DEBUG_INFO STREQUAL "lines")
  add_compile_options($<$<CONFIG:Debug,RelWithDebInfo>:-g1>)
endif()

if(DEFORMSERVO_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

function(deformservo_strict target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Wold-style-cast -Wcast-align
    -Woverloaded-virtual -Wmissing-declarations -Wdouble-promotion -Wformat=2
    -Wimplicit-fallthrough)
  if(DEFORMSERVO_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
