add_subdirectory(sim)
add_subdirectory(client)
add_subdirectory(tools)
