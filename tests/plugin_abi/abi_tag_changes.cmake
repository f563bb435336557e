# The ABI tag cannot lie: hashed with the build's own function (cmake/LarmorAbiTag.cmake), a
# copy of the public include tree gives the tag this build compiled into abi_tag.hpp, and one
# edited header, one added header or one removed header each give another tag.
#   cmake -DMODULE=... -DSOURCE_INCLUDE=... -DGENERATED_TAG=... -DWORK=... -P abi_tag_changes.cmake
include(${MODULE})

function(expect_hash what include_dir relation reference)
  larmor_headers_hash(${include_dir} hash)
  if(relation STREQUAL "EQUAL" AND NOT hash STREQUAL reference)
    message(FATAL_ERROR "${what}: hash ${hash}, expected ${reference}")
  elseif(relation STREQUAL "DIFFERENT" AND hash STREQUAL reference)
    message(FATAL_ERROR "${what}: the hash stayed ${hash}")
  endif()
  message(STATUS "${what}: ${hash}")
endfunction()

file(READ ${GENERATED_TAG} generated)
string(REGEX MATCH "LARMOR_SDK_HEADERS_HASH \"([0-9a-f]+)\"" found "${generated}")
if(NOT found)
  message(FATAL_ERROR "${GENERATED_TAG} has no LARMOR_SDK_HEADERS_HASH")
endif()
set(built ${CMAKE_MATCH_1})

file(REMOVE_RECURSE ${WORK})
file(COPY ${SOURCE_INCLUDE}/larmor DESTINATION ${WORK})
expect_hash("copy of the headers" ${WORK} EQUAL ${built})

# A boundary type of a domain library: one more member in the flight metadata.
set(edited ${WORK}/larmor/flight/flight.hpp)
file(READ ${edited} original)
string(REPLACE "class FlightMeta" "class FlightMeta /* edited */" changed "${original}")
if(changed STREQUAL original)
  message(FATAL_ERROR "flight.hpp has no 'class FlightMeta' to edit")
endif()
file(WRITE ${edited} "${changed}")
expect_hash("flight.hpp edited" ${WORK} DIFFERENT ${built})
file(WRITE ${edited} "${original}")
expect_hash("flight.hpp restored" ${WORK} EQUAL ${built})

# A whitespace-only edit of the plugin entry counts too: the tag hashes bytes, not meaning.
set(entry ${WORK}/larmor/plugin.hpp)
file(READ ${entry} original)
file(WRITE ${entry} "${original}\n")
expect_hash("plugin.hpp with one more newline" ${WORK} DIFFERENT ${built})
file(WRITE ${entry} "${original}")

file(WRITE ${WORK}/larmor/geo/new_type.hpp "#pragma once\nstruct NewType {};\n")
expect_hash("a header added" ${WORK} DIFFERENT ${built})
file(REMOVE ${WORK}/larmor/geo/new_type.hpp)

file(REMOVE ${WORK}/larmor/units.hpp)
expect_hash("a header removed" ${WORK} DIFFERENT ${built})

file(REMOVE_RECURSE ${WORK})
