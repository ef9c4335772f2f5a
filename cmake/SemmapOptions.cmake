# Compiler flags shared by every semmap target, applied through the semmap_options interface target.
add_library(semmap_options INTERFACE)
target_compile_options(semmap_options INTERFACE -Wall -Wextra -Wpedantic -Wshadow)
if(SEMMAP_WERROR)
  target_compile_options(semmap_options INTERFACE -Werror)
endif()
if(SEMMAP_SANITIZE)
  target_compile_options(semmap_options INTERFACE -fsanitize=address,undefined -fno-omit-frame-pointer
                                                  -fno-sanitize-recover=undefined
                                                  # After the build type's flags, so these win:
                                                  # -O1 as AddressSanitizer suggests, and line
                                                  # tables only, enough for its stack traces.
                                                  # Half the build time of -O2 -g.
                                                  -O1 -g1)
  target_link_options(semmap_options INTERFACE -fsanitize=address,undefined)
endif()
