#pragma once
// Where this build's project sources and build tree are: bundled data, the map cache, the default
// data folder next to the project. The values live in one source generated at configure time
// (target maploc_build_paths), not in compile definitions, so every other object compiles the
// same in every checkout and a compiler cache shares it between checkouts.
namespace maploc {
const char* BuildSourceDir();
const char* BuildBinaryDir();
}  // namespace maploc

#define MAPLOC_SOURCE_DIR (::maploc::BuildSourceDir())
#define MAPLOC_BINARY_DIR (::maploc::BuildBinaryDir())
