#include "server/http/http_server.hpp"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <deque>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "server/serve/cueing_server.hpp"
#include "controllers/core/text_input.hpp"
#include "server/http/api.hpp"

namespace otolith::server {
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {
constexpr std::size_t kBodyLimit = 64 * 1024;
constexpr std::size_t kClientQueue = 8;        // frames waiting per WebSocket client, then it drops
constexpr std::size_t kWsReadLimit = 4 * 1024;  // clients have nothing to say
constexpr auto kTimeout = std::chrono::seconds(30);
constexpr auto kRefusalTimeout = std::chrono::seconds(5);  // a connection beyond the cap
constexpr auto kAcceptBackoff = std::chrono::milliseconds(100);

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == websocket::error::closed || ec == net::error::eof ||
      ec == beast::error::timeout)
    return;
  std::fprintf(stderr, "otolith http: %s: %s\n", what, ec.message().c_str());
}

// A request the parser refused (not a closed or timed-out connection).
bool parser_error(const beast::error_code& ec) {
  return ec.category() == http::make_error_code(http::error::bad_method).category() &&
         ec != http::error::partial_message && ec != http::error::short_read;
}
}  // namespace

class WsSession;

struct HttpServer::Impl {
  CueingServer& server;
  std::string listen;
  std::size_t max_connections = 64, max_ws = 16;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer accept_timer{ioc};
  net::steady_timer stream_timer{ioc};
  std::vector<std::weak_ptr<WsSession>> clients;
  std::thread thread;
  std::chrono::nanoseconds stream_period{};
  // Counted on the HTTP thread, read by stream_statistics().
  std::atomic<std::size_t> http_sessions{0}, ws_sessions{0}, refusing{0};
  std::atomic<unsigned long long> refused{0}, accept_errors{0}, exceptions{0};
  unsigned long long accept_burst = 0;  // consecutive accept errors, for one log line per burst
  bool cap_logged = false, ws_cap_logged = false;  // one line per burst at a cap
  std::atomic<bool> stopping{false}, failed{false};
  mutable std::mutex stats_mutex;
  StreamStatistics stats;
  std::vector<double> build_us;

  Impl(CueingServer& s, std::string l) : server(s), listen(std::move(l)) {}
  void accept();
  void accept_later();
  void stream_tick();
  void finish_streams();
  void run();
  void caught(const char* where, const char* what) {
    exceptions.fetch_add(1, std::memory_order_relaxed);
    std::fprintf(stderr, "otolith http: %s: %s (caught; the server continues)\n", where,
                 otolith::printable(what).c_str());
  }
};

/// Counts a live connection of one kind for as long as it exists.
class Slot {
 public:
  explicit Slot(std::atomic<std::size_t>& counter) : counter_(&counter) { counter_->fetch_add(1); }
  ~Slot() { counter_->fetch_sub(1); }
  Slot(const Slot&) = delete;
  Slot& operator=(const Slot&) = delete;

 private:
  std::atomic<std::size_t>* counter_;
};

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, HttpServer::Impl& impl)
      : ws_(std::move(socket)), impl_(impl), slot_(impl.ws_sessions) {}

  void run(http::request<http::string_body> request) {
    websocket::stream_base::timeout timeout = websocket::stream_base::timeout::suggested(beast::role_type::server);
    // Ping an idle client and drop it when it does not answer: a client that stops reading (its
    // queue full, a write stuck) frees its slot within the idle timeout.
    timeout.handshake_timeout = std::chrono::seconds(10);
    timeout.idle_timeout = std::chrono::seconds(30);
    timeout.keep_alive_pings = true;
    ws_.set_option(timeout);
    ws_.read_message_max(kWsReadLimit);
    ws_.text(true);
    ws_.async_accept(request, beast::bind_front_handler(&WsSession::on_accept, shared_from_this()));
  }

  /// One frame for this client; dropped when its queue is full.
  bool send(const std::shared_ptr<const std::string>& frame) {
    if (!open_) return true;
    if (queue_.size() >= kClientQueue) return false;
    queue_.push_back(frame);
    if (queue_.size() == 1) write_next();
    return true;
  }
  bool open() const { return open_; }
  /// The server is stopping: `frame` (the last one, whatever the queue holds), then a close
  /// (going away) once it is written.
  void finish(const std::shared_ptr<const std::string>& frame) {
    if (!open_) return;
    closing_ = true;
    queue_.push_back(frame);
    if (queue_.size() == 1) write_next();
  }

 private:
  void on_accept(beast::error_code ec) {
    if (ec) return fail(ec, "websocket accept");
    open_ = true;
    impl_.clients.push_back(shared_from_this());
    ws_.async_read(read_buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }
  void on_read(beast::error_code ec, std::size_t) {
    if (ec) {
      open_ = false;
      if (ec == websocket::error::message_too_big) {
        std::fprintf(stderr, "otolith http: a WebSocket client sent a message over %zu bytes: closed\n", kWsReadLimit);
        return;
      }
      return fail(ec, "websocket read");
    }
    read_buffer_.consume(read_buffer_.size());  // clients have nothing to say; keep reading for close
    ws_.async_read(read_buffer_, beast::bind_front_handler(&WsSession::on_read, shared_from_this()));
  }
  void write_next() {
    ws_.async_write(net::buffer(*queue_.front()), beast::bind_front_handler(&WsSession::on_write, shared_from_this()));
  }
  void on_write(beast::error_code ec, std::size_t) {
    if (ec) {
      open_ = false;
      queue_.clear();
      return fail(ec, "websocket write");
    }
    queue_.pop_front();
    if (!queue_.empty() && open_) write_next();
    if (queue_.empty() && closing_ && open_) {
      open_ = false;
      ws_.async_close(websocket::close_code::going_away, [self = shared_from_this()](beast::error_code) {});
    }
  }

  websocket::stream<beast::tcp_stream> ws_;
  HttpServer::Impl& impl_;
  Slot slot_;
  beast::flat_buffer read_buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  bool open_ = false;
  bool closing_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  /// `refuse`: the connection is beyond http.max_connections; its request is answered 503.
  HttpSession(tcp::socket&& socket, HttpServer::Impl& impl, bool refuse)
      : stream_(std::move(socket)), impl_(impl), refuse_(refuse), slot_(refuse ? impl.refusing : impl.http_sessions) {}
  void run() { read(); }

 private:
  void read() {
    parser_.emplace();
    parser_->body_limit(kBodyLimit);
    stream_.expires_after(refuse_ ? kRefusalTimeout : kTimeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) return close();
    if (ec == http::error::body_limit)
      return respond(api::error_response(413, "request body larger than 64 KiB", 11, false), false);
    if (ec == http::error::header_limit)
      return respond(api::error_response(431, "request header larger than 8 KiB", 11, false), false);
    if (ec && parser_error(ec))
      return respond(api::error_response(400, "malformed request: " + ec.message(), 11, false), false);
    if (ec) return fail(ec, "http read");
    try {
      dispatch(parser_->release());
    } catch (const std::exception& e) {
      impl_.caught("request", e.what());
      respond(api::error_response(500, "internal error", 11, false), false);
    }
  }

  void dispatch(http::request<http::string_body> request) {
    const bool head = request.method() == http::verb::head;
    if (refuse_) {
      impl_.refused.fetch_add(1, std::memory_order_relaxed);
      return respond(api::error_response(503, "too many connections (http.max_connections)", request.version(), false), head);
    }
    if (auto refusal = api::admission(impl_.server.config().http, impl_.listen, request))
      return respond(std::move(*refusal), head);
    if (websocket::is_upgrade(request)) {
      if (request.target() != "/ws")
        return respond(api::error_response(404, "no WebSocket at this path", request.version(), false), head);
      if (impl_.ws_sessions.load() >= impl_.max_ws) {
        impl_.refused.fetch_add(1, std::memory_order_relaxed);
        if (!impl_.ws_cap_logged)
          std::fprintf(stderr, "otolith http: WebSocket client limit (%zu) reached: refusing with 503\n", impl_.max_ws);
        impl_.ws_cap_logged = true;
        return respond(api::error_response(503, "too many WebSocket clients (http.max_websocket_clients)",
                                           request.version(), false), head);
      }
      impl_.ws_cap_logged = false;
      std::make_shared<WsSession>(stream_.release_socket(), impl_)->run(std::move(request));
      return;
    }
    api::Response response;
    try {
      response = api::handle(impl_.server, request);
    } catch (const std::exception& e) {
      impl_.caught("request", e.what());
      response = api::error_response(500, "internal error", request.version(), request.keep_alive());
    } catch (...) {
      impl_.caught("request", "unknown exception");
      response = api::error_response(500, "internal error", request.version(), request.keep_alive());
    }
    respond(std::move(response), head);
  }

  /// Writes `response` (for HEAD: its headers only, Content-Length as for GET).
  void respond(http::response<http::string_body> response, bool head) {
    if (head) response.body().clear();  // prepare_payload() already set the GET's Content-Length
    auto shared = std::make_shared<http::response<http::string_body>>(std::move(response));
    const bool keep_alive = shared->keep_alive() && !refuse_;
    http::async_write(stream_, *shared, [self = shared_from_this(), shared, keep_alive](beast::error_code ec, std::size_t) {
      if (ec) return fail(ec, "http write");
      if (!keep_alive) return self->close();
      self->read();
    });
  }

  void close() {
    beast::error_code ec;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ec);
  }

  beast::tcp_stream stream_;
  HttpServer::Impl& impl_;
  bool refuse_;
  Slot slot_;
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

void HttpServer::Impl::accept_later() {
  accept_timer.expires_after(kAcceptBackoff);
  accept_timer.async_wait([this](beast::error_code ec) {
    if (!ec && acceptor.is_open()) accept();
  });
}

void HttpServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (!acceptor.is_open() || ec == net::error::operation_aborted) return;
    if (ec) {
      // E.g. EMFILE: the connection stays in the backlog; try again shortly, one line per burst.
      accept_errors.fetch_add(1, std::memory_order_relaxed);
      if (accept_burst++ == 0)
        std::fprintf(stderr, "otolith http: accept: %s; retrying every %lld ms\n", ec.message().c_str(),
                     static_cast<long long>(kAcceptBackoff.count()));
      return accept_later();
    }
    if (accept_burst > 0) {
      std::fprintf(stderr, "otolith http: accept works again after %llu failed attempts\n", accept_burst);
      accept_burst = 0;
    }
    try {
      const std::size_t open = http_sessions.load() + ws_sessions.load();
      if (open < max_connections) {
        cap_logged = false;
        std::make_shared<HttpSession>(std::move(socket), *this, false)->run();
      } else {
        if (!cap_logged)
          std::fprintf(stderr, "otolith http: connection limit (%zu) reached: refusing with 503\n", max_connections);
        cap_logged = true;
        if (refusing.load() < max_connections) {
          std::make_shared<HttpSession>(std::move(socket), *this, true)->run();
        } else {
          refused.fetch_add(1, std::memory_order_relaxed);  // far beyond the cap: just close
        }
      }
    } catch (const std::exception& e) {
      caught("accept", e.what());
    }
    accept();
  });
}

void HttpServer::Impl::stream_tick() {
  stream_timer.expires_after(stream_period);
  stream_timer.async_wait([this](beast::error_code ec) {
    if (ec) return;
    try {
      // Drop closed clients; build the frame once, share it.
      std::vector<std::shared_ptr<WsSession>> live;
      for (auto& weak : clients)
        if (auto c = weak.lock(); c && c->open()) live.push_back(c);
      clients.assign(live.begin(), live.end());
      if (!live.empty()) {
        const auto t0 = std::chrono::steady_clock::now();
        auto frame = std::make_shared<const std::string>(api::json_text(api::status_json(server)));
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
        unsigned long long dropped = 0;
        for (auto& c : live) dropped += c->send(frame) ? 0 : 1;
        std::lock_guard<std::mutex> lock(stats_mutex);
        stats.frames += live.size();
        stats.dropped += dropped;
        if (build_us.size() < 100000) build_us.push_back(us);
      }
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.clients = live.size();
    } catch (const std::exception& e) {
      caught("stream", e.what());
    }
    stream_tick();  // always re-armed
  });
}

// The final frame (the loop has ended: PARKED, or FAULT at neutral) to every stream client, then
// a close: a page sees the mode the server stopped in, and that it stopped.
void HttpServer::Impl::finish_streams() {
  try {
    auto frame = std::make_shared<const std::string>(api::json_text(api::status_json(server)));
    for (auto& weak : clients)
      if (auto c = weak.lock(); c && c->open()) c->finish(frame);
  } catch (const std::exception& e) {
    caught("final frame", e.what());
  }
}

void HttpServer::Impl::run() {
  // A handler that throws anyway (every known one catches) unwinds out of run(): log it, run on.
  while (true) {
    try {
      ioc.run();
      break;
    } catch (const std::exception& e) {
      caught("handler", e.what());
    } catch (...) {
      caught("handler", "unknown exception");
    }
  }
  if (!stopping.load()) {
    failed.store(true);
    std::fprintf(stderr, "otolith http: the HTTP thread ended unexpectedly\n");
  }
}

HttpServer::HttpServer(CueingServer& server, const std::string& listen)
    : impl_(std::make_unique<Impl>(server, listen)) {
  const HttpSettings& settings = server.config().http;
  if (!loopback_listen(listen) && settings.token.empty() && !settings.allow_unauthenticated)
    throw std::runtime_error("http: " + listen +
                             " is reachable from the network: set http.token (or http.allow_unauthenticated: true)");
  impl_->max_connections = static_cast<std::size_t>(std::max(1, settings.max_connections));
  impl_->max_ws = static_cast<std::size_t>(std::max(0, settings.max_websocket_clients));
  ListenAddress parsed;  // validated at config load and by `serve --http`; checked again here
  if (const std::string why = parse_listen_address(listen, parsed); !why.empty() || listen.empty())
    throw std::runtime_error("http: bad listen address '" + listen + "': " + (why.empty() ? "empty" : why));
  const std::string& host = parsed.host;
  const unsigned short port = parsed.port;
  beast::error_code ec;
  const auto address = net::ip::make_address(host == "localhost" ? "127.0.0.1" : host, ec);
  if (ec) throw std::runtime_error("http: bad listen address '" + listen + "': " + ec.message());
  const tcp::endpoint endpoint(address, static_cast<unsigned short>(port));
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("http: cannot listen on " + listen + ": " + ec.message());
  impl_->stream_period = std::chrono::nanoseconds(static_cast<long long>(1e9 / settings.stream_rate_hz));
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  impl_->accept();
  impl_->stream_tick();
  impl_->thread = std::thread([this] { impl_->run(); });
}

void HttpServer::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->stopping.store(true);
  net::post(impl_->ioc, [this] { impl_->finish_streams(); });
  // The clients' closes, for at most a second (a client that does not answer is abandoned).
  for (int i = 0; i < 100 && impl_->ws_sessions.load() > 0; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  net::post(impl_->ioc, [this] {
    beast::error_code ec;
    impl_->acceptor.close(ec);
    impl_->accept_timer.cancel();
    impl_->stream_timer.cancel();
  });
  impl_->ioc.stop();
  impl_->thread.join();
}

bool HttpServer::failed() const { return impl_->failed.load(); }

void HttpServer::post(std::function<void()> task) {
  net::post(impl_->ioc, [impl = impl_.get(), task = std::move(task)] {
    try {
      task();
    } catch (const std::exception& e) {
      impl->caught("task", e.what());
    } catch (...) {
      impl->caught("task", "unknown exception");
    }
  });
}

HttpServer::StreamStatistics HttpServer::stream_statistics() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  StreamStatistics s = impl_->stats;
  s.connections = impl_->http_sessions.load() + impl_->ws_sessions.load();
  s.refused_over_limit = impl_->refused.load();
  s.accept_errors = impl_->accept_errors.load();
  s.handler_exceptions = impl_->exceptions.load();
  if (!impl_->build_us.empty()) {
    std::vector<double> v = impl_->build_us;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    s.frame_build_us_median = v[v.size() / 2];
  }
  return s;
}

}  // namespace otolith::server
