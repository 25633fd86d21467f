# binpick_set_warnings(target): the project's warning set, -Werror behind BINPICK_WERROR,
# and the sanitizers named in BINPICK_SANITIZE.
function(binpick_set_warnings target)
  target_compile_options(${target} PRIVATE
    -Wall -Wextra -Wpedantic -Wshadow -Wnon-virtual-dtor -Woverloaded-virtual)
  if(BINPICK_WERROR)
    target_compile_options(${target} PRIVATE -Werror)
  endif()
  if(BINPICK_SANITIZE)
    list(JOIN BINPICK_SANITIZE "," _san)
    target_compile_options(${target} PRIVATE -fsanitize=${_san} -fno-omit-frame-pointer)
    target_link_options(${target} PUBLIC -fsanitize=${_san})
    # Eigen turns to its own aligned allocator under AddressSanitizer, while the libraries we
    # link (Orocos KDL, PCL) were built with malloc's: memory one allocates, the other frees.
    # glibc's malloc aligns to 16 bytes with or without ASan, so keep Eigen on it everywhere.
    target_compile_definitions(${target} PRIVATE EIGEN_MALLOC_ALREADY_ALIGNED=1)
  endif()
endfunction()
