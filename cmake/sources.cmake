# hoverlab_check_listed(SOURCES...): every .cpp file in the calling folder
# must be in SOURCES. The libraries list their sources by name (a reader sees
# what is built, and a stray file is not compiled in silently); this check
# stops a new file from being left out of the list, which would show up only
# as a link error somewhere else.
function(hoverlab_check_listed)
  file(GLOB present RELATIVE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  foreach(file ${present})
    if(NOT file IN_LIST ARGN)
      file(RELATIVE_PATH folder ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
      message(FATAL_ERROR "${folder}/${file} is not in the source list of ${folder}/CMakeLists.txt: "
                          "add it there (or delete the file)")
    endif()
  endforeach()
endfunction()
