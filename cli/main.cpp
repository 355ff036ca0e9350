// SPDX-License-Identifier: Apache-2.0
// plumbctl entry point: parses the command line and runs one command.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include <CLI/CLI.hpp>

#include "commands.hpp"
#include "plumb/version.hpp"

int main(int argc, char** argv) {
  // Diagnostics go to stderr; stdout is reserved for the command's output.
  spdlog::set_default_logger(spdlog::stderr_color_mt("plumbctl"));
  spdlog::set_pattern("plumbctl: %l: %v");

  CLI::App app{"plumbctl - tower tilt monitoring: geodesy, calibration and the plumbd client"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("plumbctl ") + plumb::kVersionLineSuffix,
                       "print the version and the commit it was built from, and exit");
  int exit_code = plumbctl::kExitOk;
  plumbctl::register_geodesy(app, &exit_code);
  plumbctl::register_calib(app, &exit_code);
  plumbctl::register_probe(app, &exit_code);
  plumbctl::register_daemon(app, &exit_code);
  plumbctl::register_alarms(app, &exit_code);
  plumbctl::register_export(app, &exit_code);
  plumbctl::register_plot(app, &exit_code);

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return plumbctl::kExitUsage;
  }
  return exit_code;
}
