// `meshmorph serve`: a local HTTP server with the editor page (web/, embedded) and its JSON API
// (docs/editor.md). One user at a time; requests may come concurrently and never corrupt the state;
// a morph runs on its own thread, with progress and cancellation.
#pragma once

#include <cstddef>
#include <memory>
#include <string>

namespace meshmorph::serve {

struct ServerOptions {
  std::string host = "127.0.0.1";
  int port = 8080;                    // 0: any free port (see Server::bind)
  std::string source, target;        // meshes named on the command line (may be empty)
  std::string features;              // features file named on the command line (may be empty)
  std::size_t max_upload_bytes = 256u << 20;  // request bodies above this are refused (413)
  std::size_t max_faces = 2'000'000;          // meshes above this are refused (400)
  bool quiet = false;                 // no request log / progress on stderr
};

class Server {
 public:
  /// Loads the meshes and the features named in the options; throws InputError/TopologyError
  /// (as the CLI does) when they are bad.
  explicit Server(ServerOptions options);
  ~Server();
  Server(const Server&) = delete;
  Server& operator=(const Server&) = delete;

  /// Binds the listening socket; returns the port (the free one chosen when the port is 0).
  /// Throws IoError when the address cannot be bound.
  int bind();
  /// Serves until stop() (blocks). bind() first.
  void listen();
  /// Stops listening, cancels a running morph and waits for it. Thread-safe.
  void stop();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace meshmorph::serve
