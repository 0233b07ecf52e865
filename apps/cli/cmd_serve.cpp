// meshmorph serve [SOURCE TARGET] [--features F] [--host H] [--port P] [--open]
#include <netdb.h>
#include <signal.h>
#include <sys/socket.h>

#include <cstdlib>
#include <iostream>
#include <thread>

#include "../serve/server.h"
#include "commands.h"
#include "meshmorph/errors.h"

namespace meshmorph::cli {
namespace {

// The host as a listening address: a numeric address or a name that resolves (else an InputError
// with the resolver's reason).
void check_host(const std::string& host) {
  addrinfo hints{};
  hints.ai_family = AF_UNSPEC;
  hints.ai_socktype = SOCK_STREAM;
  hints.ai_flags = AI_PASSIVE;
  addrinfo* found = nullptr;
  const int rc = host.empty() ? EAI_NONAME : getaddrinfo(host.c_str(), nullptr, &hints, &found);
  if (found) freeaddrinfo(found);
  if (rc != 0) throw InputError("serve: --host '" + host + "' is not an address this machine can listen on (" + gai_strerror(rc) + ")");
}

// The address to put in the printed URL: the loopback for a wildcard, IPv6 in brackets.
std::string url_host(const std::string& host) {
  if (host == "0.0.0.0") return "127.0.0.1";
  if (host == "::") return "[::1]";
  if (host.find(':') != std::string::npos && host.front() != '[') return "[" + host + "]";
  return host;
}

}  // namespace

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
            check_host(o->host);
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
            const std::string url = "http://" + url_host(o->host) + ":" + std::to_string(port) + "/";
            std::cout << "meshmorph serve: open " << url << " in a browser (Ctrl-C stops)" << std::endl;
            if (o->open) {
              // (xdg-open runs in the background: only its absence can be told here.)
              if (std::system("command -v xdg-open >/dev/null 2>&1") != 0) warn(global, "--open: xdg-open is not installed; open " + url + " yourself");
              else if (std::system(("xdg-open '" + url + "' >/dev/null 2>&1 &").c_str()) != 0) warn(global, "--open: could not start a browser; open " + url + " yourself");
            }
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
