// meshmorph serve [SOURCE TARGET] [--features F] [--host H] [--port P] [--open]
#include <signal.h>

#include <cstdlib>
#include <iostream>
#include <thread>

#include "../serve/server.h"
#include "commands.h"
#include "meshmorph/errors.h"

namespace meshmorph::cli {

Command add_serve(CLI::App& app, const GlobalOptions& global) {
  struct Opts {
    std::string source, target, features, host = "127.0.0.1";
    int port = 8080;
    bool open = false;
    std::size_t max_faces = 2'000'000, max_upload_mb = 256;
  };
  auto o = std::make_shared<Opts>();
  CLI::App* sub = app.add_subcommand("serve", "Start the editor in the browser: pick features, compute, preview and download the morph");
  sub->add_option("SOURCE", o->source, "Source mesh to start with (or upload one in the page; the target may be uploaded too)");
  sub->add_option("TARGET", o->target, "Target mesh to start with");
  sub->add_option("--features", o->features, "Features file to start with (JSON; docs/formats.md)");
  sub->add_option("--host", o->host, "Address to listen on (127.0.0.1: this machine only; 0.0.0.0: every network)");
  sub->add_option("--port", o->port, "Port (0: any free port)")->check(CLI::Range(0, 65535));
  sub->add_flag("--open", o->open, "Open the page in the default browser (xdg-open)");
  sub->add_option("--max-faces", o->max_faces, "Refuse meshes with more faces")->check(CLI::PositiveNumber);
  sub->add_option("--max-upload-mb", o->max_upload_mb, "Refuse uploads above this size, MB")->check(CLI::PositiveNumber);
  return {sub, [o, &global] {
            if (o->host.empty() || o->host.find_first_not_of("0123456789abcdefABCDEF.:-[]localhost") != std::string::npos)
              throw InputError("serve: --host " + o->host + " is not an address");
            // SIGINT/SIGTERM are taken by a thread that stops the server (pool threads inherit the mask).
            sigset_t signals;
            sigemptyset(&signals);
            sigaddset(&signals, SIGINT);
            sigaddset(&signals, SIGTERM);
            pthread_sigmask(SIG_BLOCK, &signals, nullptr);

            serve::ServerOptions so;
            so.host = o->host;
            so.port = o->port;
            so.source = o->source;
            so.target = o->target;
            so.features = o->features;
            so.max_faces = o->max_faces;
            so.max_upload_bytes = o->max_upload_mb << 20;
            so.quiet = global.quiet;
            serve::Server server(so);
            const int port = server.bind();
            const std::string host = o->host == "0.0.0.0" ? "127.0.0.1" : o->host;
            const std::string url = "http://" + host + ":" + std::to_string(port) + "/";
            std::cout << "meshmorph serve: open " << url << " in a browser (Ctrl-C stops)" << std::endl;
            if (o->open && std::system(("xdg-open '" + url + "' >/dev/null 2>&1 &").c_str()) != 0)
              warn(global, "could not start a browser; open " + url + " yourself");
            std::thread waiter([&server, signals] {
              int sig = 0;
              sigwait(&signals, &sig);
              server.stop();
            });
            server.listen();
            // listen() returned: stopped by a signal, or the socket failed. Wake the waiter if needed.
            pthread_kill(waiter.native_handle(), SIGTERM);
            waiter.join();
            if (!global.quiet) std::cerr << "meshmorph serve: stopped\n";
            return 0;
          }};
}

}  // namespace meshmorph::cli
