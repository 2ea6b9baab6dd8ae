# Compile settings for deformservo's own targets: strict warnings (errors by default) and the
# optional sanitizer build. Third-party headers come in as SYSTEM includes and stay quiet.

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
