#include "server/http/http_server.hpp"

#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "server/app/cueing_server.hpp"
#include "server/http/api.hpp"

namespace otolith::server {
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {
constexpr std::size_t kBodyLimit = 64 * 1024;
constexpr std::size_t kClientQueue = 8;     // frames waiting per WebSocket client, then it drops
constexpr auto kTimeout = std::chrono::seconds(30);

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == websocket::error::closed || ec == net::error::eof) return;
  std::fprintf(stderr, "otolith http: %s: %s\n", what, ec.message().c_str());
}
}  // namespace

class WsSession;

struct HttpServer::Impl {
  CueingServer& server;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer stream_timer{ioc};
  std::vector<std::weak_ptr<WsSession>> clients;
  std::thread thread;
  std::chrono::nanoseconds stream_period;
  mutable std::mutex stats_mutex;
  StreamStatistics stats;
  std::vector<double> build_us;

  Impl(CueingServer& s) : server(s) {}
  void accept();
  void stream_tick();
};

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, HttpServer::Impl& impl) : ws_(std::move(socket)), impl_(impl) {}

  void run(http::request<http::string_body> request) {
    ws_.set_option(websocket::stream_base::timeout::suggested(beast::role_type::server));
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
    if (!queue_.empty()) write_next();
  }

  websocket::stream<beast::tcp_stream> ws_;
  HttpServer::Impl& impl_;
  beast::flat_buffer read_buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  bool open_ = false;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  HttpSession(tcp::socket&& socket, HttpServer::Impl& impl) : stream_(std::move(socket)), impl_(impl) {}
  void run() { read(); }

 private:
  void read() {
    parser_.emplace();
    parser_->body_limit(kBodyLimit);
    stream_.expires_after(kTimeout);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (ec == http::error::end_of_stream) return close();
    if (ec == http::error::body_limit) return respond(api::error_response(413, "request body larger than 64 KiB", 11, false));
    if (ec) return fail(ec, "http read");
    http::request<http::string_body> request = parser_->release();
    if (websocket::is_upgrade(request)) {
      if (request.target() != "/ws") return respond(api::error_response(404, "no WebSocket at this path", request.version(), false));
      std::make_shared<WsSession>(stream_.release_socket(), impl_)->run(std::move(request));
      return;
    }
    respond(api::handle(impl_.server, request));
  }

  void respond(http::response<http::string_body> response) {
    auto shared = std::make_shared<http::response<http::string_body>>(std::move(response));
    const bool keep_alive = shared->keep_alive();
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
  beast::flat_buffer buffer_;
  std::optional<http::request_parser<http::string_body>> parser_;
};

void HttpServer::Impl::accept() {
  acceptor.async_accept(net::make_strand(ioc), [this](beast::error_code ec, tcp::socket socket) {
    if (ec) {
      if (ec != net::error::operation_aborted) fail(ec, "accept");
      if (!acceptor.is_open()) return;
    } else {
      std::make_shared<HttpSession>(std::move(socket), *this)->run();
    }
    accept();
  });
}

void HttpServer::Impl::stream_tick() {
  stream_timer.expires_after(stream_period);
  stream_timer.async_wait([this](beast::error_code ec) {
    if (ec) return;
    // Drop closed clients; build the frame once, share it.
    std::vector<std::shared_ptr<WsSession>> live;
    for (auto& weak : clients)
      if (auto c = weak.lock(); c && c->open()) live.push_back(c);
    clients.assign(live.begin(), live.end());
    if (!live.empty()) {
      const auto t0 = std::chrono::steady_clock::now();
      auto frame = std::make_shared<const std::string>(api::status_json(server).dump());
      const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
      unsigned long long dropped = 0;
      for (auto& c : live) dropped += c->send(frame) ? 0 : 1;
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.frames += live.size();
      stats.dropped += dropped;
      if (build_us.size() < 100000) build_us.push_back(us);
    }
    {
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.clients = live.size();
    }
    stream_tick();
  });
}

HttpServer::HttpServer(CueingServer& server, const std::string& listen) : impl_(std::make_unique<Impl>(server)) {
  ListenAddress parsed;  // validated at config load and by `serve --http`; checked again here
  if (const std::string why = parse_listen_address(listen, parsed); !why.empty() || listen.empty())
    throw std::runtime_error("http: bad listen address '" + listen + "': " + (why.empty() ? "empty" : why));
  const std::string& host = parsed.host;
  const unsigned short port = parsed.port;
  beast::error_code ec;
  const auto address = net::ip::make_address(host == "localhost" ? "127.0.0.1" : host, ec);
  if (ec) throw std::runtime_error("http: bad listen address '" + listen + "': " + ec.message());
  const tcp::endpoint endpoint(address, port);
  impl_->acceptor.open(endpoint.protocol(), ec);
  if (!ec) impl_->acceptor.set_option(net::socket_base::reuse_address(true), ec);
  if (!ec) impl_->acceptor.bind(endpoint, ec);
  if (!ec) impl_->acceptor.listen(net::socket_base::max_listen_connections, ec);
  if (ec) throw std::runtime_error("http: cannot listen on " + listen + ": " + ec.message());
  impl_->stream_period = std::chrono::nanoseconds(static_cast<long long>(1e9 / server.config().http.stream_rate_hz));
}

HttpServer::~HttpServer() { stop(); }

void HttpServer::start() {
  impl_->accept();
  impl_->stream_tick();
  impl_->thread = std::thread([this] { impl_->ioc.run(); });
}

void HttpServer::stop() {
  if (!impl_->thread.joinable()) return;
  net::post(impl_->ioc, [this] {
    beast::error_code ec;
    impl_->acceptor.close(ec);
    impl_->stream_timer.cancel();
  });
  impl_->ioc.stop();
  impl_->thread.join();
}

void HttpServer::post(std::function<void()> task) { net::post(impl_->ioc, std::move(task)); }

HttpServer::StreamStatistics HttpServer::stream_statistics() const {
  std::lock_guard<std::mutex> lock(impl_->stats_mutex);
  StreamStatistics s = impl_->stats;
  if (!impl_->build_us.empty()) {
    std::vector<double> v = impl_->build_us;
    std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
    s.frame_build_us_median = v[v.size() / 2];
  }
  return s;
}

}  // namespace otolith::server
