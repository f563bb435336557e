# larmor_headers_hash(<include dir> <hash var> [HEADERS <list var>])
# The first 16 hex digits of the SHA-256 over "<relative path> <SHA-256 of the file>" lines of
# every larmor/**/*.hpp under <include dir>, sorted by path: the header part of the SDK's ABI
# tag (sdk/CMakeLists.txt, abi_tag.hpp). Any edit to any public header, and any header added,
# removed or renamed, changes it. Works in a project and in script mode (cmake -P), so a test
# can hash an edited copy of the include tree with exactly this code.
include_guard(GLOBAL)
function(larmor_headers_hash include_dir hash_var)
  cmake_parse_arguments(PARSE_ARGV 2 ARG "" "HEADERS" "")
  file(GLOB_RECURSE headers RELATIVE ${include_dir} ${include_dir}/larmor/*.hpp)
  list(SORT headers)
  set(digests "")
  foreach(header IN LISTS headers)
    file(SHA256 ${include_dir}/${header} digest)
    string(APPEND digests "${header} ${digest}\n")
  endforeach()
  string(SHA256 sha256 "${digests}")
  string(SUBSTRING ${sha256} 0 16 hash)
  set(${hash_var} ${hash} PARENT_SCOPE)
  if(ARG_HEADERS)
    set(${ARG_HEADERS} ${headers} PARENT_SCOPE)
  endif()
endfunction()
