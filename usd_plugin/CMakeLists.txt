# CMakeLists.txt — the patchrelax USD file-format plugin (usdPatchRelax.so): `NAME.patchrelax` recipes open as the
# relaxed layer `patchrelax relax` writes, computed by the Rust USD processor (libpatchrelax_cxx.a, built by cargo).
#
# Against the PyPI split packages (pxr-sdf-dev 26.8 and its dependencies, in a venv):
#   cmake -S usd_plugin -B build -DCMAKE_PREFIX_PATH=$VENV/lib/python3.X/site-packages -DPATCHRELAX_USD=split
# Against an upstream OpenUSD install (pxrConfig.cmake in its root):
#   cmake -S usd_plugin -B build -Dpxr_DIR=/opt/USD -DPATCHRELAX_USD=upstream
# then: cmake --build build && cmake --install build --prefix DIR; export PXR_PLUGINPATH_NAME=DIR/lib/usd
# (DIR/lib/usd/plugInfo.json includes this plugin's and the PatchRelaxAPI schema's plugInfo.json).
cmake_minimum_required(VERSION 3.16)
project(patchrelax_usd_plugin LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
get_filename_component(PATCHRELAX_REPO "${CMAKE_CURRENT_SOURCE_DIR}/.." ABSOLUTE)

set(PATCHRELAX_USD "auto" CACHE STRING "USD to build against: split (PyPI pxr-*-dev), upstream (find_package(pxr)), auto")
set_property(CACHE PATCHRELAX_USD PROPERTY STRINGS auto split upstream)
set(PATCHRELAX_CARGO_TARGET_DIR "${PATCHRELAX_REPO}/target" CACHE PATH "cargo's target directory")
option(PATCHRELAX_BUILD_RUST "build libpatchrelax_cxx.a with cargo (off: use the one in PATCHRELAX_CARGO_TARGET_DIR)" ON)
set(PATCHRELAX_CARGO "cargo" CACHE STRING "cargo executable")

# --- Pixar's USD: only Sdf (and what it brings: Tf, Ar, Plug, Vt, …) is used.
set(PATCHRELAX_PXR_TARGET "")
if(PATCHRELAX_USD STREQUAL "split" OR PATCHRELAX_USD STREQUAL "auto")
    find_package(pxr-sdf CONFIG QUIET)
    if(pxr-sdf_FOUND)
        set(PATCHRELAX_PXR_TARGET pxr::sdf)
        message(STATUS "patchrelax: USD from the split packages (pxr-sdf ${pxr-sdf_VERSION})")
    elseif(PATCHRELAX_USD STREQUAL "split")
        message(FATAL_ERROR "PATCHRELAX_USD=split: pxr-sdf-config.cmake not found; put the site-packages folder "
                            "holding pxr-sdf/ (pip install pxr-sdf-dev) on CMAKE_PREFIX_PATH")
    endif()
endif()
if(NOT PATCHRELAX_PXR_TARGET)
    find_package(pxr CONFIG REQUIRED)
    if(TARGET sdf)
        set(PATCHRELAX_PXR_TARGET sdf)
    else()
        message(FATAL_ERROR "find_package(pxr) found ${pxr_DIR} but it defines no 'sdf' target")
    endif()
    message(STATUS "patchrelax: USD from an OpenUSD install (${pxr_DIR})")
endif()

# --- The Rust side: the cxx bridge's static library and its generated headers.
set(PATCHRELAX_PROFILE_DIR "${PATCHRELAX_CARGO_TARGET_DIR}/release")
set(PATCHRELAX_RUST_LIB "${PATCHRELAX_PROFILE_DIR}/libpatchrelax_cxx.a")
if(PATCHRELAX_BUILD_RUST)
    add_custom_target(patchrelax_rust
        COMMAND ${CMAKE_COMMAND} -E env "CARGO_TARGET_DIR=${PATCHRELAX_CARGO_TARGET_DIR}"
                ${PATCHRELAX_CARGO} build --release -p patchrelax-cxx --lib
        WORKING_DIRECTORY "${PATCHRELAX_REPO}"
        BYPRODUCTS "${PATCHRELAX_RUST_LIB}"
        COMMENT "cargo build --release -p patchrelax-cxx"
        USES_TERMINAL)
endif()

add_library(usdPatchRelax SHARED src/fileFormat.cpp)
set_target_properties(usdPatchRelax PROPERTIES PREFIX "" CXX_VISIBILITY_PRESET hidden)
target_compile_definitions(usdPatchRelax PRIVATE MFB_PACKAGE_NAME=usdPatchRelax MFB_ALT_PACKAGE_NAME=usdPatchRelax)
# -Wno-deprecated: USD's tf/hashset.h includes <ext/hash_set> (USD's own build silences it the same way).
target_compile_options(usdPatchRelax PRIVATE -Wall -Wno-deprecated)
target_include_directories(usdPatchRelax PRIVATE "${PATCHRELAX_PROFILE_DIR}/cxxbridge")
# The Rust library's symbols stay inside the plugin (--exclude-libs); every symbol the plugin needs must come from
# the libraries named here (-z defs); NEEDED lists only the USD libraries actually used (--as-needed).
target_link_options(usdPatchRelax PRIVATE "LINKER:--exclude-libs,ALL" "LINKER:-z,defs" "LINKER:--as-needed")
target_link_libraries(usdPatchRelax PRIVATE ${PATCHRELAX_PXR_TARGET} "${PATCHRELAX_RUST_LIB}" pthread dl m)
if(PATCHRELAX_BUILD_RUST)
    add_dependencies(usdPatchRelax patchrelax_rust)
endif()

# --- Install: DIR/lib/usdPatchRelax.so and DIR/lib/usd/{plugInfo.json, patchrelax/, patchRelaxSchema/}.
set(PATCHRELAX_PLUGIN_LIBRARY_PATH "../../usdPatchRelax.so")
configure_file(plugin/plugInfo.json.in "${CMAKE_CURRENT_BINARY_DIR}/plugInfo.json" @ONLY)
install(TARGETS usdPatchRelax LIBRARY DESTINATION lib)
install(FILES "${CMAKE_CURRENT_BINARY_DIR}/plugInfo.json" DESTINATION lib/usd/patchrelax/resources)
install(FILES plugin/plugInfo.root.json DESTINATION lib/usd RENAME plugInfo.json)
install(FILES "${PATCHRELAX_REPO}/schemas/plugInfo.json" "${PATCHRELAX_REPO}/schemas/generatedSchema.usda"
              "${PATCHRELAX_REPO}/schemas/schema.usda"
        DESTINATION lib/usd/patchRelaxSchema/resources)
