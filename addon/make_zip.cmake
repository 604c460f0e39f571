# cmake -DSTAGE=build/addon -DZIP=out.zip -P make_zip.cmake: zip the staged package, leaving out
# byte-code caches that tests may have written there.
file(GLOB_RECURSE files RELATIVE ${STAGE} ${STAGE}/meshcap/*)
list(FILTER files EXCLUDE REGEX "__pycache__|\\.pyc$")
file(REMOVE ${ZIP})
execute_process(COMMAND ${CMAKE_COMMAND} -E tar cf ${ZIP} --format=zip ${files}
                WORKING_DIRECTORY ${STAGE} RESULT_VARIABLE result)
if(NOT result EQUAL 0)
  message(FATAL_ERROR "could not write ${ZIP}")
endif()
