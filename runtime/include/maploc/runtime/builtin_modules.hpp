#pragma once
namespace maploc::runtime {
/// Registers `ping` and `relay` (bench_ping_t source and pass-through).
void RegisterBuiltinModules();
}  // namespace maploc::runtime
