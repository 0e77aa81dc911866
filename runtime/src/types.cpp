#include "maploc/runtime/types.hpp"

#include <cstdio>

#include "maploc/all_types.hpp"

namespace maploc::runtime {

std::string TypeNameOfFingerprint(int64_t fingerprint) {
#define MAPLOC_TYPE_CASE(T) \
  if (fingerprint == maploc::T::getHash()) return std::string("maploc.") + #T;
  MAPLOC_FOR_EACH_LCM_TYPE(MAPLOC_TYPE_CASE)
#undef MAPLOC_TYPE_CASE
  return "";
}

std::string DescribeFingerprint(int64_t fingerprint) {
  std::string name = TypeNameOfFingerprint(fingerprint);
  if (!name.empty()) return name;
  char buf[64];
  std::snprintf(buf, sizeof(buf), "an unknown type (fingerprint 0x%016llx)",
                static_cast<unsigned long long>(fingerprint));
  return buf;
}

}  // namespace maploc::runtime
