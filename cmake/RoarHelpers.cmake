# Small helpers shared by the module CMakeLists files.

# roar_embed_files(OUT_VAR NAMESPACE ns FILES f1 f2 ...)
# Generates a .cc that holds the given text files as string constants in
# namespace `ns`, as `std::span<const EmbeddedFile> files()`; the .cc path is
# returned in OUT_VAR. Used to build the SQL migrations into the server so that
# it never looks for them on disk.
function(roar_embed_files out_var)
  cmake_parse_arguments(ARG "" "NAMESPACE;NAME" "FILES" ${ARGN})
  set(out "${CMAKE_CURRENT_BINARY_DIR}/${ARG_NAME}.cc")
  add_custom_command(
    OUTPUT "${out}"
    COMMAND ${CMAKE_COMMAND} -DOUT=${out} -DNS=${ARG_NAMESPACE}
            "-DFILES=${ARG_FILES}" -P "${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake"
    DEPENDS ${ARG_FILES} "${PROJECT_SOURCE_DIR}/cmake/EmbedFiles.cmake"
    COMMENT "Embedding ${ARG_NAME}"
    VERBATIM)
  set(${out_var} "${out}" PARENT_SCOPE)
endfunction()
