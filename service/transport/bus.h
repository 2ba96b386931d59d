// The message bus between coordinator, workers and clients: named topics carrying
// Protobuf messages in the fixed DDS frame (proto/dds/perch_frame.idl). An interface, so the
// coordinator and worker are written against it and tests can wrap the real DDS bus with
// fault injection; CreateDdsBus() is the Cyclone DDS implementation. Topics, keys and QoS:
// service/PROTOCOL.md.
//
// Thread-safety: Publish() may be called from any thread; Receive() from one thread.
#pragma once

#include <google/protobuf/message_lite.h>

#include <cstdint>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "common/util/status.h"

namespace perch::service {

enum class Topic : int {
  kCoordinator = 0,  // coordinator -> all: epoch (transient-local)
  kSweeps,           // coordinator -> workers: resolved specs by sweep (transient-local)
  kAssignments,      // coordinator -> one worker (its partition)
  kWorkerStatus,     // worker -> coordinator: announcements; liveliness lease 0.5 s
  kResults,          // worker -> coordinator
  kRequests,         // client -> coordinator
  kReplies,          // coordinator -> client (keyed by client id)
};
inline constexpr int kNumTopics = 7;
const char* TopicName(Topic t);

/// A received frame.
struct Message {
  Topic topic = Topic::kCoordinator;
  uint64_t key = 0;
  uint64_t sender = 0;  // the frame's sender field: what the writer claims to be
  /// The DDS participant that wrote the frame (a hash of its GUID; 0 if unknown). Unlike
  /// `sender`, the writer cannot choose it: it is what Cyclone matched the sample to.
  uint64_t participant = 0;
  std::string kind;
  std::string payload;
  /// The partition of the reader that took it ("" = default). With DDS Security only the
  /// identities the permissions allow can write in a partition: the coordinator takes a
  /// result's worker from it (PROTOCOL.md, "Partitions").
  std::string partition;
  /// False for an instance that lost all its writers (e.g. a worker whose liveliness
  /// lease expired); payload is then empty.
  bool alive = true;
};

/// A subscription: a topic, and for partitioned topics the partition ("" = default).
struct Subscription {
  Topic topic;
  std::string partition;
};

struct BusCounters {
  uint64_t published = 0;
  uint64_t publish_failures = 0;
  uint64_t received = 0;
  uint64_t lost_instances = 0;
  uint64_t incompatible_qos = 0;
};

class Bus {
 public:
  virtual ~Bus() = default;
  /// Publishes `payload` (serialised `kind`) on `topic`, instance `key`, in `partition`.
  virtual Status Publish(Topic topic, uint64_t key, std::string_view kind,
                         const std::string& payload, const std::string& partition = "") = 0;
  /// Waits up to `timeout_ms` for frames on the subscribed topics and appends them.
  virtual Status Receive(std::vector<Message>* out, int timeout_ms) = 0;
  /// True once a reader of `topic` in `partition` (another process) matches our writer,
  /// waiting up to `timeout_ms` (creates the writer if needed).
  virtual bool WaitForReader(Topic topic, const std::string& partition, int timeout_ms) = 0;
  virtual BusCounters counters() const = 0;
  /// Adds a reader (e.g. the coordinator's reader of one worker's results). Same thread as
  /// Receive(). Fails with Cyclone's error, e.g. when DDS Security does not allow it.
  virtual Status Subscribe(const Subscription& s) = 0;
  /// Deletes the reader Subscribe() added (no-op if there is none).
  virtual void Unsubscribe(const Subscription& s) = 0;

  /// Serialises and publishes a Protobuf message (kind = its full type name).
  Status PublishMessage(Topic topic, uint64_t key, const google::protobuf::MessageLite& m,
                        const std::string& partition = "");
};

struct BusOptions {
  uint32_t domain = 0;
  std::string config_xml;  // Cyclone DDS configuration (XML text)
  uint64_t sender_id = 0;
  std::vector<Subscription> subscriptions;
};

/// Creates the Cyclone DDS bus. Fails with Unavailable and Cyclone's return code when the
/// domain or participant cannot be created (e.g. a config naming a missing interface).
StatusOr<std::unique_ptr<Bus>> CreateDdsBus(const BusOptions& options);

/// Perch's default Cyclone configuration (deploy/cyclonedds/loopback.xml, compiled in).
const char* DefaultDdsConfig();

/// The configuration to use: the file `path` if given (error names it if unreadable), else
/// $PERCH_DDS_CONFIG if set, else the loopback default.
StatusOr<std::string> LoadDdsConfig(const std::string& path);

/// The domain id: `flag` if >= 0, else $PERCH_DDS_DOMAIN, else 0.
uint32_t ResolveDomain(int flag);

/// A worker or client id as written in logs, partitions and the store: 16 lower-case hex digits.
std::string HexId(uint64_t id);

/// Partition of a worker's assignments: "w-<hex id>" on a plain domain, and under DDS
/// Security "w/<identity>/<hex id>", identity being the common name of the worker's
/// certificate (its permissions grant only "w/<identity>/*").
std::string WorkerPartition(uint64_t worker_id, const std::string& identity = "");

/// Partition a worker writes its results in: "r-<hex id>", or "r/<identity>/<hex id>".
std::string ResultPartition(uint64_t worker_id, const std::string& identity = "");

/// True if `name` can be an identity in partition names (what make-lab-pki.sh issues:
/// letters, digits, '.', '_', '-', starting with a letter or digit; at most 64).
bool ValidIdentityName(const std::string& name);

/// A random 64-bit id (process ids for workers and clients).
uint64_t RandomId();

/// FNV-1a 64 of a string (instance keys for sweep ids).
uint64_t HashKey(std::string_view s);

}  // namespace perch::service
