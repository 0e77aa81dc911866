# Debian's GeographicLib ships a Find module in a non-standard place and a .pc; find it directly.
# Defines GeographicLib::GeographicLib.
find_path(GeographicLib_INCLUDE_DIR GeographicLib/UTMUPS.hpp)
find_library(GeographicLib_LIBRARY NAMES GeographicLib Geographic)
include(FindPackageHandleStandardArgs)
find_package_handle_standard_args(GeographicLib REQUIRED_VARS GeographicLib_LIBRARY GeographicLib_INCLUDE_DIR)
if(GeographicLib_FOUND AND NOT TARGET GeographicLib::GeographicLib)
  add_library(GeographicLib::GeographicLib INTERFACE IMPORTED)
  set_target_properties(GeographicLib::GeographicLib PROPERTIES
    INTERFACE_INCLUDE_DIRECTORIES "${GeographicLib_INCLUDE_DIR}"
    INTERFACE_LINK_LIBRARIES "${GeographicLib_LIBRARY}")
endif()
