// The dashboard and HTTP API (docs/reference/http-api.md), Boost.Beast in the server's process, one
// I/O thread. Shaped after Beast's advanced_server / chat-multi examples: an HTTP session per
// connection with body limits and timeouts; a WebSocket session per /ws client with one write in
// flight and a bounded queue (a slow client loses frames, never slows anyone else); one shared
// immutable buffer per frame.
//
// Under attack the operator keeps a way in (issue 26): a connection must bring a whole request
// within 10 s of connecting or of its last answer (60 s between requests that carried the token);
// at http.max_connections_per_address or http.max_connections a new connection closes the oldest
// idle one (one waiting for, or still receiving, a request; from the same address at the per-address
// cap, else from the address with the most, the unauthenticated first), so a flood of idle or slow
// sockets only ever replaces its own; only when every connection is busy is it answered 503. At
// http.max_websocket_clients a new stream replaces a client that does not read (its queue full),
// else the oldest. Session files (api::FileDownload) and the API's file work (api::Reply::later:
// configuration save and restore, an operator's note and its fsynced sidecar) run on a second thread, the file thread:
// a download streams in chunks of 64 KiB with back-pressure, at most http.max_downloads at once (half of them per
// address; 503 with Retry-After beyond), a client that takes nothing for 20 s is dropped. It never touches an algorithm
// the loop is using: it configures new instances and hands them over through CueingServer::switch_algorithm().
#pragma once

#include <functional>
#include <memory>
#include <string>

namespace otolith::server {

class CueingServer;

class HttpServer {
 public:
  /// Binds to `listen` ("HOST:PORT"); throws std::runtime_error when it cannot, or when `listen` is
  /// not loopback and neither http.token nor http.allow_unauthenticated is set.
  HttpServer(CueingServer& server, const std::string& listen);
  ~HttpServer();
  void start();
  void stop();
  /// Runs `task` on the HTTP thread (e.g. a SIGHUP reload), serialized with the requests.
  void post(std::function<void()> task);
  /// True once the HTTP thread has ended other than through stop() (it logs why). Every exception
  /// of a request or handler is caught, logged and survived, so this means something unforeseen:
  /// the caller should park the platform (the API and SIGHUP reloads are gone).
  bool failed() const;
  /// Frames sent, frames dropped for slow clients, and the cost of building one frame [µs].
  struct StreamStatistics {
    unsigned long long frames = 0, dropped = 0, clients = 0;
    unsigned long long connections = 0;         ///< open now (HTTP and WebSocket)
    unsigned long long refused_over_limit = 0;  ///< answered 503 or closed: connection or client cap
    unsigned long long reclaimed = 0;           ///< idle (or not reading) connections closed to make room
    unsigned long long accept_errors = 0;       ///< accept() failures (e.g. EMFILE), each backed off
    unsigned long long handler_exceptions = 0;  ///< caught on the HTTP thread (500 or logged)
    double frame_build_us_median = 0.0;
  };
  StreamStatistics stream_statistics() const;

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace otolith::server
