# cmake -DHEADER=<generated .hpp> -P LcmDecodeGuards.cmake: bounds checks for lcm-gen's C++ decoders.
# lcm-gen 1.5.3 sizes a variable-length array from its count field before checking the count
# against the bytes left (`this->data.resize(this->size)`), and a string from its length prefix
# minus one without checking the prefix is at least one. A message with a negative count or length
# throws std::length_error out of decode() (std::terminate in the runtime's noexcept Input::Take:
# one damaged datagram ends the process); a count of 2^31 - 1 in a 30-byte message allocates and
# zero-fills 2 GB in a module's Step. Every element takes at least one byte on the wire, so a count
# above the bytes left, or below zero, cannot belong to a valid message: decode() returns -1 (the
# runtime counts it as a decode error). Found by tests/fuzz (fuzz_messages); the inputs are kept in
# tests/fuzz/regressions/messages/.
file(READ "${HEADER}" text)
if(text MATCHES "maploc-decode-guards")
  return()
endif()
string(REGEX REPLACE "\n( +)this->([A-Za-z0-9_]+(\\[a[0-9]+\\])*)\\.resize\\(this->([A-Za-z0-9_]+)\\);"
       "\n\\1if (this->\\4 < 0 || this->\\4 > maxlen - pos) return -1;\n\\1this->\\2.resize(this->\\4);" text "${text}")
string(REGEX REPLACE "if\\((__[A-Za-z0-9_]*len_*) > maxlen - pos\\) return -1;"
       "if (\\1 < 1 || \\1 > maxlen - pos) return -1;" text "${text}")
file(WRITE "${HEADER}" "// maploc-decode-guards: bounds checks added by cmake/LcmDecodeGuards.cmake\n${text}")
