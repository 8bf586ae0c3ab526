# evb_set_warnings(target): the project's warning set, -Werror when EVB_WERROR is on.
function(evb_set_warnings target)
  target_compile_options(${target} PRIVATE -Wall -Wextra -Wpedantic -Wshadow)
  if(EVB_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
endfunction()
