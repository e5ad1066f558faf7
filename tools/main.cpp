// safehull: conservative collision geometry for robot meshes.
#include <clocale>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "cli.hpp"
#include "safehull/error.hpp"

using namespace safehull;

static void print_usage(FILE* out) {
  std::fprintf(out, "usage: safehull COMMAND ...\n\ncommands:\n");
  for (const auto& [name, command] : cli::commands())
    std::fprintf(out, "  %-10s %s\n             %s\n", name.c_str(), command.summary,
                 command.usage);
}

int main(int argc, char** argv) {
  std::setlocale(LC_ALL, "C");
  if (argc < 2 || !std::strcmp(argv[1], "--help") || !std::strcmp(argv[1], "-h")) {
    print_usage(argc < 2 ? stderr : stdout);
    return argc < 2 ? 2 : 0;
  }
  auto it = cli::commands().find(argv[1]);
  if (it == cli::commands().end()) {
    std::fprintf(stderr, "safehull: unknown command '%s'\n", argv[1]);
    print_usage(stderr);
    return 2;
  }
  for (int i = 2; i < argc; ++i)
    if (!std::strcmp(argv[i], "--help") || !std::strcmp(argv[i], "-h")) {
      const cli::Command& c = it->second;
      std::printf("usage: safehull %s %s\n\n%s.\n\n%s", argv[1], c.usage, c.summary,
                  c.help ? c.help : "");
      return 0;
    }
  try {
    return it->second.run(argc - 1, argv + 1);
  } catch (const cli::UsageError& e) {
    std::fprintf(stderr, "safehull %s: %s\nusage: safehull %s %s\n", argv[1], e.message.c_str(),
                 argv[1], it->second.usage);
    return 2;
  } catch (const Error& e) {
    std::fprintf(stderr, "safehull %s: error: %s\n", argv[1], e.what());
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "safehull %s: error: %s\n", argv[1], e.what());
    return 1;
  }
}
