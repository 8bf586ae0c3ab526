# The Python package `evb`: the pybind11 extension evb_native (fit, score, the client, the
# environments) and the pure-Python modules beside it (envs, wrappers), assembled in
# ${PROJECT_BINARY_DIR}/python/evb so that PYTHONPATH=build/python imports it.

# Debian's interpreter: it is the one python3-numpy and python3-pybind11 are built for (another
# python3 first on PATH may lack NumPy)
if(NOT Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy REQUIRED)
# pybind11's own FindPython path would look again: hand it this interpreter
set(PYBIND11_FINDPYTHON ON)
find_package(pybind11 CONFIG REQUIRED)

set(EVB_PYTHON_PACKAGE_DIR ${PROJECT_BINARY_DIR}/python/evb)

# no link-time optimisation of the module: pybind11 adds -flto to a Release module unless this is
# defined, and GCC then links it in serial LTRANS jobs (about a minute of every clean build); the
# module is glue around the static libraries, which are not LTO objects anyway
set(CMAKE_INTERPROCEDURAL_OPTIMIZATION OFF)

pybind11_add_module(evb_native
  evb_module.cc
  bindings/arrays.cc
  bindings/model_bindings.cc
  bindings/client_bindings.cc
  bindings/env_bindings.cc
)
target_include_directories(evb_native PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_features(evb_native PRIVATE cxx_std_20)
target_link_libraries(evb_native PRIVATE evb::core evb::io evb::client evb::protocol evb::sim TBB::tbb)
evb_set_warnings(evb_native)
# the static libraries the module links go into a shared object, so they are compiled as
# position-independent code (the programs link the same objects: one build's tools and module run
# the same machine code); without semantic interposition the compiler still inlines and calls
# their functions directly, as in the executables' code
set(EVB_PYTHON_LINKED_LIBRARIES evb_base evb_io evb_nn evb_core evb_protocol evb_cli evb_client evb_sim)
set_target_properties(${EVB_PYTHON_LINKED_LIBRARIES} PROPERTIES POSITION_INDEPENDENT_CODE ON)
foreach(library ${EVB_PYTHON_LINKED_LIBRARIES})
  target_compile_options(${library} PRIVATE -fno-semantic-interposition)
endforeach()
# the libraries' symbols stay inside the module
target_link_options(evb_native PRIVATE -Wl,--exclude-libs,ALL)
set_target_properties(evb_native PROPERTIES
  LIBRARY_OUTPUT_DIRECTORY ${EVB_PYTHON_PACKAGE_DIR}
  RUNTIME_OUTPUT_DIRECTORY ${EVB_PYTHON_PACKAGE_DIR})

# the pure-Python part, copied next to the extension at build time
set(EVB_PYTHON_SOURCES evb/__init__.py evb/envs.py evb/wrappers.py)
set(evb_python_copied)
foreach(file ${EVB_PYTHON_SOURCES})
  set(out ${PROJECT_BINARY_DIR}/python/${file})
  add_custom_command(OUTPUT ${out}
    COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/${file} ${out}
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${file}
    COMMENT "python/${file}"
    VERBATIM)
  list(APPEND evb_python_copied ${out})
endforeach()
add_custom_target(evb_python ALL DEPENDS ${evb_python_copied} evb_native)

# cmake --install: the package where the interpreter looks under the prefix (Debian's python
# reads <prefix>/lib/python3.X/dist-packages for /usr/local, others site-packages)
if(EXISTS /usr/lib/python3/dist-packages)
  set(evb_python_packages dist-packages)
else()
  set(evb_python_packages site-packages)
endif()
set(EVB_PYTHON_INSTALL_DIR
    lib/python${Python3_VERSION_MAJOR}.${Python3_VERSION_MINOR}/${evb_python_packages}/evb
    CACHE STRING "Where cmake --install puts the evb package, relative to the prefix")
install(TARGETS evb_native LIBRARY DESTINATION ${EVB_PYTHON_INSTALL_DIR})
install(FILES ${EVB_PYTHON_SOURCES} DESTINATION ${EVB_PYTHON_INSTALL_DIR})
