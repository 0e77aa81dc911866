#pragma once
// The page and its script, embedded at build time from tools/view/assets/ (embed_assets.cmake):
// the server reads no file per request and needs nothing installed next to the binary.
#include <string>

namespace maploc::view {
const std::string& IndexHtml();
const std::string& AppJs();
}  // namespace maploc::view
