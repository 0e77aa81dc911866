# Sourced by the other scripts: paths of the project, its venv and build folder.
maploc_root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
maploc_venv="${MAPLOC_VENV:-$maploc_root/.venv}"
maploc_build="${MAPLOC_BUILD_DIR:-$maploc_root/build}"
maploc_site() { "$maploc_venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])'; }
maploc_need_setup() {
  [ -x "$maploc_venv/bin/lcm-gen" ] && cmp -s "$maploc_root/requirements.txt" "$maploc_venv/.maploc-requirements" \
    && [ -f /usr/include/catch2/catch.hpp ] && [ -f /usr/include/suitesparse/cholmod.h ] \
    && [ -d /usr/include/osmium ] && [ -f /usr/include/CLI/CLI.hpp ] && [ -f /usr/include/httplib.h ] \
    && command -v ninja >/dev/null
}
