#include "server/http/http_server.hpp"

// Session files are streamed in chunks of this size (Beast's file_body reads one per write).
#define BOOST_BEAST_FILE_BUFFER_SIZE 65536

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <boost/asio/executor_work_guard.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/post.hpp>
#include <boost/asio/steady_timer.hpp>
#include <boost/asio/strand.hpp>
#include <boost/beast/core.hpp>
#include <boost/beast/http.hpp>
#include <boost/beast/websocket.hpp>
#include <chrono>
#include <cstdio>
#include <deque>
#include <functional>
#include <list>
#include <map>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "controllers/core/text_input.hpp"
#include "server/http/api.hpp"
#include "server/serve/cueing_server.hpp"

namespace otolith::server {
namespace beast = boost::beast;
namespace http = beast::http;
namespace websocket = beast::websocket;
namespace net = boost::asio;
using tcp = net::ip::tcp;
using Clock = std::chrono::steady_clock;

namespace {
constexpr std::size_t kBodyLimit = 64 * 1024;
constexpr std::size_t kClientQueue = 8;         // frames waiting per WebSocket client, then it drops
constexpr std::size_t kWsReadLimit = 4 * 1024;  // clients have nothing to say
// A connection must bring a whole request within kIdleTimeout of connecting or of its last answer;
// one whose last request carried the bearer token may wait kAuthenticatedIdleTimeout between
// requests (a reading body counts as the request's).
constexpr auto kIdleTimeout = std::chrono::seconds(10);
constexpr auto kAuthenticatedIdleTimeout = std::chrono::seconds(60);
constexpr auto kRefusalTimeout = std::chrono::seconds(5);  // a connection beyond the cap
constexpr auto kDownloadStall = std::chrono::seconds(20);  // a download whose client takes nothing
constexpr auto kAcceptBackoff = std::chrono::milliseconds(100);
constexpr int kMaxFileJobs = 4;  // saves, restores and notes waiting for the file thread

void fail(beast::error_code ec, const char* what) {
  if (ec == net::error::operation_aborted || ec == websocket::error::closed || ec == net::error::eof ||
      ec == beast::error::timeout || ec == net::error::bad_descriptor || ec == net::error::broken_pipe ||
      ec == net::error::connection_reset)  // a client that went away
    return;
  std::fprintf(stderr, "otolith http: %s: %s\n", what, ec.message().c_str());
}

// A request the parser refused (not a closed or timed-out connection).
bool parser_error(const beast::error_code& ec) {
  return ec.category() == http::make_error_code(http::error::bad_method).category() &&
         ec != http::error::partial_message && ec != http::error::short_read;
}

// One open connection as the caps see it (HTTP thread only).
struct Tracked {
  enum class Kind { kHttp, kWebSocket } kind = Kind::kHttp;
  net::ip::address address;
  Clock::time_point since;     ///< HTTP: waiting for a request since; WebSocket: connected since
  bool idle = true;            ///< HTTP: waiting for (or receiving) a request, nothing in progress
  bool authenticated = false;  ///< its last request carried the bearer token
  bool evicted = false;        ///< closed by the caps; gone once its handlers have run
  std::function<void()> close;
  std::function<bool()> lagging;  ///< WebSocket: its queue is full (it does not read)
};
}  // namespace

class WsSession;

struct HttpServer::Impl {
  CueingServer& server;
  std::string listen;
  std::size_t max_connections = 64, max_ws = 16, max_per_address = 16, max_downloads = 8;
  // Declared before the io_contexts: sessions still queued in them refer to these when destroyed.
  std::list<Tracked> tracked;
  std::mutex downloads_mutex;  // downloads end on the file thread
  std::size_t downloads = 0;
  std::map<net::ip::address, std::size_t> downloads_by_address;
  std::atomic<int> file_jobs{0};
  // The file thread: downloads and the API's file work, never the API itself.
  net::io_context file_ioc{1};
  std::optional<net::executor_work_guard<net::io_context::executor_type>> file_work;
  std::thread file_thread;
  net::io_context ioc{1};
  tcp::acceptor acceptor{ioc};
  net::steady_timer accept_timer{ioc};
  net::steady_timer stream_timer{ioc};
  std::vector<std::weak_ptr<WsSession>> clients;
  std::thread thread;
  std::chrono::nanoseconds stream_period{};
  // Counted on the HTTP thread, read by stream_statistics().
  std::atomic<std::size_t> http_sessions{0}, ws_sessions{0}, refusing{0};
  std::atomic<unsigned long long> refused{0}, reclaimed{0}, accept_errors{0}, exceptions{0};
  unsigned long long accept_burst = 0;  // consecutive accept errors, for one log line per burst
  bool cap_logged = false, address_cap_logged = false, ws_cap_logged = false;  // one line per burst at a cap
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

  std::list<Tracked>::iterator track(Tracked t) { return tracked.insert(tracked.end(), std::move(t)); }
  std::size_t live(Tracked::Kind kind, const net::ip::address* from = nullptr) const {
    std::size_t n = 0;
    for (const auto& t : tracked) n += !t.evicted && t.kind == kind && (from == nullptr || t.address == *from);
    return n;
  }
  /// Closes one connection to make room, "the oldest idle first". For an HTTP connection: one
  /// waiting for a request (from `from` only if given; else from the address with the most
  /// connections; the unauthenticated before the authenticated; the oldest); with no `from`, else
  /// a WebSocket client that does not read, else the oldest one (a page must load even when the
  /// streams fill every connection). For a WebSocket client: one that does not read, else the
  /// oldest. False when nothing may be closed (every HTTP connection busy with a request).
  bool reclaim(const net::ip::address* from, Tracked::Kind kind);
};

namespace {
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
}  // namespace

bool HttpServer::Impl::reclaim(const net::ip::address* from, Tracked::Kind kind) {
  std::map<net::ip::address, std::size_t> per_address;
  for (const auto& t : tracked)
    if (!t.evicted) ++per_address[t.address];
  auto worse = [&](const Tracked& a, const Tracked& b) {  // a is the better one to close
    if (from == nullptr && per_address[a.address] != per_address[b.address])
      return per_address[a.address] > per_address[b.address];
    if (a.authenticated != b.authenticated) return !a.authenticated;
    return a.since < b.since;
  };
  Tracked* chosen = nullptr;
  const auto consider = [&](bool (*eligible)(const Tracked&)) {
    for (auto& t : tracked)
      if (!t.evicted && eligible(t) && (from == nullptr || t.address == *from) && (!chosen || worse(t, *chosen)))
        chosen = &t;
  };
  if (kind == Tracked::Kind::kHttp) {
    consider([](const Tracked& t) { return t.kind == Tracked::Kind::kHttp && t.idle; });
    if (chosen == nullptr && from == nullptr)
      consider([](const Tracked& t) { return t.kind == Tracked::Kind::kWebSocket && t.lagging && t.lagging(); });
    if (chosen == nullptr && from == nullptr)
      consider([](const Tracked& t) { return t.kind == Tracked::Kind::kWebSocket; });
  } else {  // a WebSocket client for another: one that does not read, else the oldest
    consider([](const Tracked& t) { return t.kind == Tracked::Kind::kWebSocket && t.lagging && t.lagging(); });
    if (chosen == nullptr) consider([](const Tracked& t) { return t.kind == Tracked::Kind::kWebSocket; });
  }
  if (chosen == nullptr) return false;
  chosen->evicted = true;
  reclaimed.fetch_add(1, std::memory_order_relaxed);
  if (chosen->close) chosen->close();
  return true;
}

class WsSession : public std::enable_shared_from_this<WsSession> {
 public:
  WsSession(tcp::socket&& socket, HttpServer::Impl& impl, net::ip::address address)
      : ws_(std::move(socket)), impl_(impl), slot_(impl.ws_sessions) {
    Tracked t;
    t.kind = Tracked::Kind::kWebSocket;
    t.address = address;
    t.since = Clock::now();
    t.idle = false;
    t.close = [this] {
      beast::error_code ec;
      ws_.next_layer().socket().shutdown(tcp::socket::shutdown_both, ec);
      ws_.next_layer().socket().close(ec);
      open_ = false;
    };
    t.lagging = [this] { return queue_.size() >= kClientQueue; };
    tracked_ = impl_.track(std::move(t));
  }
  ~WsSession() { impl_.tracked.erase(tracked_); }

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
    if (tracked_->evicted) return;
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
  std::list<Tracked>::iterator tracked_;
  beast::flat_buffer read_buffer_;
  std::deque<std::shared_ptr<const std::string>> queue_;
  bool open_ = false;
  bool closing_ = false;
};

/// A session file streamed on the file thread: the response's head, then the file in chunks, the
/// next chunk read only once the last one is written (back-pressure: a client that reads slowly
/// costs one chunk of memory, one that reads nothing for kDownloadStall is dropped).
class DownloadSession : public std::enable_shared_from_this<DownloadSession> {
 public:
  DownloadSession(tcp::socket&& socket, http::response<http::file_body>&& response, HttpServer::Impl& impl,
                  net::ip::address address)
      : stream_(std::move(socket)),
        response_(std::move(response)),
        serializer_(response_),
        impl_(impl),
        address_(address) {}
  ~DownloadSession() {
    std::lock_guard<std::mutex> lock(impl_.downloads_mutex);
    --impl_.downloads;
    if (--impl_.downloads_by_address[address_] == 0) impl_.downloads_by_address.erase(address_);
  }
  void run() { write(); }

 private:
  void write() {
    stream_.expires_after(kDownloadStall);
    http::async_write_some(stream_, serializer_,
                           beast::bind_front_handler(&DownloadSession::on_write, shared_from_this()));
  }
  void on_write(beast::error_code ec, std::size_t) {
    if (ec) return fail(ec, "download");
    if (!serializer_.is_done()) return write();
    beast::error_code ignored;
    stream_.socket().shutdown(tcp::socket::shutdown_send, ignored);
  }

  beast::tcp_stream stream_;
  http::response<http::file_body> response_;
  http::response_serializer<http::file_body> serializer_;
  HttpServer::Impl& impl_;
  net::ip::address address_;
};

class HttpSession : public std::enable_shared_from_this<HttpSession> {
 public:
  /// `refuse`: the connection is beyond http.max_connections and nothing could be reclaimed; its
  /// request is answered 503.
  HttpSession(tcp::socket&& socket, HttpServer::Impl& impl, bool refuse, net::ip::address address)
      : stream_(std::move(socket)),
        impl_(impl),
        refuse_(refuse),
        slot_(refuse ? impl.refusing : impl.http_sessions),
        address_(address) {
    if (refuse_) return;
    Tracked t;
    t.kind = Tracked::Kind::kHttp;
    t.address = address;
    t.since = Clock::now();
    t.close = [this] {
      beast::error_code ec;
      stream_.socket().shutdown(tcp::socket::shutdown_both, ec);
      stream_.socket().close(ec);
    };
    tracked_ = impl_.track(std::move(t));
  }
  ~HttpSession() {
    if (tracked_) impl_.tracked.erase(*tracked_);
  }
  void run() { read(); }

 private:
  void set_idle(bool idle) {
    if (!tracked_) return;
    (*tracked_)->idle = idle;
    if (idle) (*tracked_)->since = Clock::now();
  }
  bool evicted() const { return tracked_ && (*tracked_)->evicted; }

  void read() {
    parser_.emplace();
    parser_->body_limit(kBodyLimit);
    stream_.expires_after(refuse_ ? kRefusalTimeout : authenticated_ ? kAuthenticatedIdleTimeout : kIdleTimeout);
    set_idle(true);
    http::async_read(stream_, buffer_, *parser_, beast::bind_front_handler(&HttpSession::on_read, shared_from_this()));
  }

  void on_read(beast::error_code ec, std::size_t) {
    if (evicted()) return;  // closed to make room: nothing more to say
    set_idle(false);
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
      return respond(api::error_response(503, "too many connections (http.max_connections)", request.version(), false),
                     head);
    }
    if (auto refusal = api::admission(impl_.server.config().http, impl_.listen, request))
      return respond(std::move(*refusal), head);
    const std::string& token = impl_.server.config().http.token;
    const auto authorization = request.find(http::field::authorization);
    authenticated_ = !token.empty() && authorization != request.end() &&
                     api::bearer_matches(std::string(authorization->value()), token);
    if (tracked_) (*tracked_)->authenticated = authenticated_;
    if (websocket::is_upgrade(request)) {
      if (request.target() != "/ws")
        return respond(api::error_response(404, "no WebSocket at this path", request.version(), false), head);
      if (impl_.max_ws == 0 || (impl_.live(Tracked::Kind::kWebSocket) >= impl_.max_ws &&
                                !impl_.reclaim(nullptr, Tracked::Kind::kWebSocket))) {
        impl_.refused.fetch_add(1, std::memory_order_relaxed);
        return respond(api::error_response(503, "too many WebSocket clients (http.max_websocket_clients)",
                                           request.version(), false),
                       head);
      }
      if (impl_.live(Tracked::Kind::kWebSocket) + 1 >= impl_.max_ws) {
        if (!impl_.ws_cap_logged)
          std::fprintf(stderr,
                       "otolith http: WebSocket client limit (%zu) reached: a new client replaces one that "
                       "does not read, else the oldest\n",
                       impl_.max_ws);
        impl_.ws_cap_logged = true;
      } else {
        impl_.ws_cap_logged = false;
      }
      std::make_shared<WsSession>(stream_.release_socket(), impl_, address_)->run(std::move(request));
      return;
    }
    api::Reply reply(api::error_response(500, "internal error", request.version(), request.keep_alive()));
    try {
      reply = api::handle(impl_.server, request);
    } catch (const std::exception& e) {
      impl_.caught("request", e.what());
    } catch (...) {
      impl_.caught("request", "unknown exception");
    }
    if (reply.file) return download(std::move(reply), request, head);
    if (reply.later) return later(std::move(reply.later), request, head);
    respond(std::move(reply.response), head);
  }

  // The route's file work on the file thread; its answer back here.
  void later(std::function<api::Response()> job, const http::request<http::string_body>& request, bool head) {
    if (impl_.file_jobs.load() >= kMaxFileJobs)
      return respond(
          api::error_response(503, "the server is busy with files (a save, a restore or notes): try again shortly",
                              request.version(), request.keep_alive()),
          head);
    impl_.file_jobs.fetch_add(1);
    net::post(impl_.file_ioc, [job = std::move(job), self = shared_from_this(), head, impl = &impl_,
                               version = request.version(), keep_alive = request.keep_alive()]() mutable {
      api::Response response;
      try {
        response = job();
      } catch (const std::exception& e) {
        impl->caught("file work", e.what());
        response = api::error_response(500, "internal error", version, keep_alive);
      }
      impl->file_jobs.fetch_sub(1);
      auto executor = self->stream_.get_executor();
      net::post(executor, [self = std::move(self), response = std::move(response), head]() mutable {
        self->respond(std::move(response), head);
      });
    });
  }

  // A file: opened here (a regular file, never through a link, without blocking), then handed
  // with the connection to the file thread, which streams it.
  void download(api::Reply reply, const http::request<http::string_body>& request, bool head) {
    const unsigned version = request.version();
    const int fd = ::open(reply.file->path.c_str(), O_RDONLY | O_NOFOLLOW | O_NONBLOCK | O_CLOEXEC | O_NOCTTY);
    struct stat st {};
    if (fd < 0 || ::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
      if (fd >= 0) ::close(fd);
      return respond(api::error_response(404, "the session's file is gone", version, request.keep_alive()), head);
    }
    api::Response& head_fields = reply.response;
    if (head) {  // the GET's headers, no body
      ::close(fd);
      head_fields.content_length(static_cast<std::uint64_t>(st.st_size));
      return respond(std::move(head_fields), true, false);
    }
    {
      std::lock_guard<std::mutex> lock(impl_.downloads_mutex);
      const std::size_t per_address = std::max<std::size_t>(1, impl_.max_downloads / 2);
      if (impl_.downloads >= impl_.max_downloads || impl_.downloads_by_address[address_] >= per_address) {
        if (impl_.downloads_by_address[address_] == 0) impl_.downloads_by_address.erase(address_);
        ::close(fd);
        auto busy = api::error_response(503, "too many downloads at once (http.max_downloads): try again shortly",
                                        version, request.keep_alive());
        busy.set(http::field::retry_after, "5");
        return respond(std::move(busy), false);
      }
      ++impl_.downloads;
      ++impl_.downloads_by_address[address_];
    }
    http::response<http::file_body> response{http::status::ok, version};
    for (const auto& field : head_fields) response.set(field.name_string(), field.value());
    response.keep_alive(false);
    beast::error_code ec;
    beast::file file;
    file.native_handle(fd);
    response.body().reset(std::move(file), ec);
    response.prepare_payload();
    // The connection moves to the file thread (a duplicate of its descriptor; this one is closed).
    const int socket_fd = ::dup(stream_.socket().native_handle());
    const bool v6 = stream_.socket().local_endpoint(ec).address().is_v6();
    beast::error_code ignored;
    stream_.socket().close(ignored);
    auto* impl = &impl_;
    net::post(impl_.file_ioc, [impl, socket_fd, v6, response = std::move(response), address = address_]() mutable {
      tcp::socket socket(impl->file_ioc);
      beast::error_code assign_error;
      if (socket_fd >= 0) socket.assign(v6 ? tcp::v6() : tcp::v4(), socket_fd, assign_error);
      if (socket_fd < 0 || assign_error) {
        if (socket_fd >= 0 && assign_error) ::close(socket_fd);
        std::lock_guard<std::mutex> lock(impl->downloads_mutex);
        --impl->downloads;
        if (--impl->downloads_by_address[address] == 0) impl->downloads_by_address.erase(address);
        return;
      }
      std::make_shared<DownloadSession>(std::move(socket), std::move(response), *impl, address)->run();
    });
  }

  /// Writes `response` (for HEAD: its headers only; Content-Length as for GET unless `prepared`).
  void respond(http::response<http::string_body> response, bool head, bool clear_body = true) {
    if (head && clear_body) response.body().clear();  // prepare_payload() already set the GET's Content-Length
    auto shared = std::make_shared<http::response<http::string_body>>(std::move(response));
    const bool keep_alive = shared->keep_alive() && !refuse_;
    http::async_write(stream_, *shared,
                      [self = shared_from_this(), shared, keep_alive](beast::error_code ec, std::size_t) {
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
  net::ip::address address_;
  std::optional<std::list<Tracked>::iterator> tracked_;
  bool authenticated_ = false;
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
      beast::error_code endpoint_error;
      const net::ip::address address = socket.remote_endpoint(endpoint_error).address();
      // Room by the caps, the oldest idle connection reclaimed first: per client address, then in
      // all. A flood of idle or slow sockets then only ever replaces its own oldest ones, and a
      // fresh request of the operator's always finds a place.
      bool room = true;
      // (The per-address cap counts HTTP connections: streams have their own cap.)
      if (live(Tracked::Kind::kHttp, &address) >= max_per_address) {
        room = reclaim(&address, Tracked::Kind::kHttp);
        if (!address_cap_logged)
          std::fprintf(stderr,
                       "otolith http: connections from %s reached http.max_connections_per_address (%zu): "
                       "closing its oldest idle ones\n",
                       address.to_string().c_str(), max_per_address);
        address_cap_logged = true;
      } else {
        address_cap_logged = false;
      }
      if (room && live(Tracked::Kind::kHttp) + live(Tracked::Kind::kWebSocket) >= max_connections) {
        room = reclaim(nullptr, Tracked::Kind::kHttp);
        if (!cap_logged)
          std::fprintf(stderr, "otolith http: connection limit (%zu) reached: %s\n", max_connections,
                       room ? "closing the oldest idle connections" : "refusing with 503");
        cap_logged = true;
      } else if (room) {
        cap_logged = false;
      }
      if (room) {
        std::make_shared<HttpSession>(std::move(socket), *this, false, address)->run();
      } else if (refusing.load() < max_connections) {
        std::make_shared<HttpSession>(std::move(socket), *this, true, address)->run();
      } else {
        refused.fetch_add(1, std::memory_order_relaxed);  // far beyond the cap: just close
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
      std::vector<std::shared_ptr<WsSession>> live_clients;
      for (auto& weak : clients)
        if (auto c = weak.lock(); c && c->open()) live_clients.push_back(c);
      clients.assign(live_clients.begin(), live_clients.end());
      if (!live_clients.empty()) {
        const auto t0 = std::chrono::steady_clock::now();
        auto frame = std::make_shared<const std::string>(api::json_text(api::status_json(server)));
        const double us = std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count();
        unsigned long long dropped = 0;
        for (auto& c : live_clients) dropped += c->send(frame) ? 0 : 1;
        std::lock_guard<std::mutex> lock(stats_mutex);
        stats.frames += live_clients.size();
        stats.dropped += dropped;
        if (build_us.size() < 100000) build_us.push_back(us);
      }
      std::lock_guard<std::mutex> lock(stats_mutex);
      stats.clients = live_clients.size();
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
  impl_->max_per_address =
      std::min(impl_->max_connections, static_cast<std::size_t>(std::max(1, settings.max_connections_per_address)));
  impl_->max_downloads = static_cast<std::size_t>(std::max(1, settings.max_downloads));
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

HttpServer::~HttpServer() {
  stop();
}

void HttpServer::start() {
  impl_->accept();
  impl_->stream_tick();
  impl_->file_work.emplace(impl_->file_ioc.get_executor());
  impl_->file_thread = std::thread([impl = impl_.get()] {
    while (true) {
      try {
        impl->file_ioc.run();
        break;
      } catch (const std::exception& e) {
        impl->caught("file thread", e.what());
      } catch (...) {
        impl->caught("file thread", "unknown exception");
      }
    }
  });
  impl_->thread = std::thread([this] { impl_->run(); });
}

void HttpServer::stop() {
  if (!impl_->thread.joinable()) return;
  impl_->stopping.store(true);
  net::post(impl_->ioc, [this] { impl_->finish_streams(); });
  // The clients' closes, for at most a second (a client that does not answer is abandoned).
  for (int i = 0; i < 100 && impl_->ws_sessions.load() > 0; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  net::post(impl_->ioc, [this] {
    beast::error_code ec;
    impl_->acceptor.close(ec);
    impl_->accept_timer.cancel();
    impl_->stream_timer.cancel();
  });
  impl_->ioc.stop();
  impl_->thread.join();
  impl_->file_work.reset();
  impl_->file_ioc.stop();
  if (impl_->file_thread.joinable()) impl_->file_thread.join();
}

bool HttpServer::failed() const {
  return impl_->failed.load();
}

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
  s.reclaimed = impl_->reclaimed.load();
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
