// `maploc spy`: LCM 1.5.3's lcm-spy with our message jar on the CLASSPATH so it decodes every
// maploc channel (the libbot `bot-spy` trick). Needs a display and a JRE; `maploc top` is the
// terminal alternative.
#include <unistd.h>

#include <cstdlib>
#include <filesystem>

#include "maploc/common/error.hpp"
#include "tools.hpp"

namespace maploc::tools {

namespace {
struct Args {
  std::string url;
  bool print_command = false;
  std::vector<std::string> extra;
};

void RunSpy(const Args& a) {
  namespace fs = std::filesystem;
  const fs::path lcm_jar = MAPLOC_LCM_JAR;
  const fs::path types_jar = MAPLOC_TYPES_JAR;
  // The wheel keeps its launcher in <site-packages>/bin and its jars in <site-packages>/share/java.
  const fs::path launcher = lcm_jar.parent_path().parent_path().parent_path() / "bin" / "lcm-spy";
  if (!fs::exists(types_jar))
    throw Error(types_jar.string() + " is missing: build with a JDK installed (scripts/setup installs one)");
  if (!fs::exists(launcher)) throw Error("lcm-spy launcher not found at " + launcher.string() + " (run scripts/setup)");
  std::string classpath = fs::canonical(types_jar).string();
  if (const char* cp = std::getenv("CLASSPATH")) classpath += std::string(":") + cp;
  std::vector<std::string> argv{launcher.lexically_normal().string()};
  if (!a.url.empty()) argv.insert(argv.end(), {"-l", a.url});
  argv.insert(argv.end(), a.extra.begin(), a.extra.end());
  // Image channels need more than lcm-spy's default 128 MB heap (lcm-proj/lcm#602).
  const char* jvm = std::getenv("LCM_JVM_OPT");
  const std::string jvm_opt = jvm ? jvm : "-Xmx1g -Xms128m";
  if (a.print_command) {
    std::printf("CLASSPATH=%s LCM_JVM_OPT='%s'", classpath.c_str(), jvm_opt.c_str());
    for (const auto& s : argv) std::printf(" %s", s.c_str());
    std::printf("\n");
    return;
  }
  if (std::getenv("DISPLAY") == nullptr && std::getenv("WAYLAND_DISPLAY") == nullptr)
    throw Error("lcm-spy needs a graphical display (DISPLAY is not set); use `maploc top` in a terminal");
  setenv("CLASSPATH", classpath.c_str(), 1);
  setenv("LCM_JVM_OPT", jvm_opt.c_str(), 1);
  std::vector<char*> cargv;
  for (auto& s : argv) cargv.push_back(s.data());
  cargv.push_back(nullptr);
  execv(cargv[0], cargv.data());
  throw Error("cannot start " + argv[0]);
}
}  // namespace

void RegisterSpy(cli::Cli& cli) {
  auto a = std::make_shared<Args>();
  CLI::App* c = cli.root->add_subcommand(
      "spy",
      "lcm-spy (LCM 1.5.3) with the maploc message types, so every channel is decoded. Needs a display.\n"
      "Example: maploc spy --url 'udpm://239.255.76.67:7667?ttl=0'     (maploc spy --print-command shows the command)");
  c->add_option("--url", a->url, "LCM URL (lcm-spy -l)");
  c->add_flag("--print-command", a->print_command, "print the command line instead of starting lcm-spy");
  c->add_option("extra", a->extra, "further lcm-spy arguments (after --)");
  c->callback([a] { RunSpy(*a); });
}

}  // namespace maploc::tools
