# aldmp_target_warnings(<target>): the project's warning set (and -Werror under ALDMP_STRICT),
# plus the sanitizers under ALDMP_SANITIZE. Per target, never global.
function(aldmp_target_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                         -Wno-sign-conversion)
  if(ALDMP_STRICT)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(ALDMP_SANITIZE)
    target_compile_options(${target} PRIVATE -fsanitize=address,undefined -fno-omit-frame-pointer
                           -fno-sanitize-recover=undefined)
    target_link_options(${target} PRIVATE -fsanitize=address,undefined)
  endif()
endfunction()
