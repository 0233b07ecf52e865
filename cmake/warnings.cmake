# -Wall -Wextra -Werror on meshmorph's own targets (not on dependencies).
function(meshmorph_warnings target)
  target_compile_options(${target} PRIVATE $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Werror>)
endfunction()
