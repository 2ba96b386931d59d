// Cyclone DDS implementation of Bus (C API, Debian's 0.10.2).
#include <dds/dds.h>

#include <atomic>
#include <cctype>
#include <chrono>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <future>
#include <map>
#include <mutex>
#include <random>
#include <sstream>
#include <thread>

#include "common/util/fnv.h"
#include "perch_frame.h"
#include "service/transport/bus.h"
#include "service_default_config.h"

namespace perch::service {
namespace {

struct TopicSpec {
  const char* name;
  bool transient_local;
  int32_t depth;         // keep-last depth per instance
  dds_duration_t lease;  // writer liveliness lease; 0 = infinite
};

// QoS of every topic (PROTOCOL.md explains each choice).
const TopicSpec kTopics[kNumTopics] = {
    {"perch_coordinator", true, 1, DDS_SECS(2)},
    {"perch_sweeps", true, 1, 0},
    {"perch_assignments", true, 4096, 0},
    {"perch_worker_status", false, 1, DDS_MSECS(500)},
    {"perch_results", false, 4096, 0},
    {"perch_requests", false, 8, 0},
    {"perch_replies", false, 4, 0},
};

std::string RetcodeText(dds_return_t rc) {
  return std::string(dds_strretcode(rc)) + " (" + std::to_string(rc) + ")";
}

// DDS Security (deploy/security/README.md) refuses an entity with NOT_ALLOWED_BY_SECURITY:
// say which permission of this identity's permissions document is missing.
std::string SecurityHint(dds_return_t rc, const std::string& missing) {
  if (rc != DDS_RETCODE_NOT_ALLOWED_BY_SECURITY) return "";
  return ": this identity's permissions document does not " + missing +
         " (its grant in permissions.p7s; deploy/security/README.md)";
}

std::string PartitionText(const std::string& partition) {
  return partition.empty() ? " (default partition)" : " in partition \"" + partition + "\"";
}

dds_qos_t* MakeQos(const TopicSpec& spec, bool writer) {
  dds_qos_t* q = dds_create_qos();
  dds_qset_reliability(q, DDS_RELIABILITY_RELIABLE, DDS_SECS(1));
  dds_qset_history(q, DDS_HISTORY_KEEP_LAST, spec.depth);
  if (spec.transient_local) {
    dds_qset_durability(q, DDS_DURABILITY_TRANSIENT_LOCAL);
    // A late reader gets the durability service's history, not the writer's: keep them equal.
    dds_qset_durability_service(q, 0, DDS_HISTORY_KEEP_LAST, spec.depth, DDS_LENGTH_UNLIMITED,
                                DDS_LENGTH_UNLIMITED, DDS_LENGTH_UNLIMITED);
  } else {
    dds_qset_durability(q, DDS_DURABILITY_VOLATILE);
  }
  if (writer && spec.lease > 0) dds_qset_liveliness(q, DDS_LIVELINESS_AUTOMATIC, spec.lease);
  return q;
}

class DdsBus final : public Bus {
 public:
  ~DdsBus() override { Shutdown(); }

  Status Init(const BusOptions& o) {
    sender_ = o.sender_id;
    secured_ = o.config_xml.find("<Security>") != std::string::npos;
    domain_ = dds_create_domain(o.domain, o.config_xml.c_str());
    if (domain_ == DDS_RETCODE_PRECONDITION_NOT_MET) {
      // Another bus of this process created the domain already: share it (with its
      // configuration), and own only our participant.
      domain_ = 0;
    } else if (domain_ < 0) {
      return Status::Unavailable("DDS domain " + std::to_string(o.domain) +
                                 " could not be created: " + RetcodeText(domain_) +
                                 " (check the Cyclone configuration: interface names, XML)");
    }
    participant_ = dds_create_participant(o.domain, nullptr, nullptr);
    if (participant_ < 0) {
      std::string hint;
      if (secured_) {
        hint =
            ": DDS Security refused this identity (certificate expired, not yet valid or not "
            "signed by the IdentityCA, wrong private key, permissions or governance not "
            "signed by the PermissionsCA or not granting domain " +
            std::to_string(o.domain) + "; Cyclone's message above says which)";
      }
      return Status::Unavailable("DDS participant: " + RetcodeText(participant_) + hint);
    }
    waitset_ = dds_create_waitset(participant_);
    if (waitset_ < 0) return Status::Unavailable("DDS waitset: " + RetcodeText(waitset_));
    for (const Subscription& s : o.subscriptions) {
      if (Status st = Subscribe(s); !st.ok()) return st;
    }
    return Status::Ok();
  }

  Status Publish(Topic topic, uint64_t key, std::string_view kind, const std::string& payload,
                 const std::string& partition) override {
    dds_entity_t writer = 0;
    if (Status st = Writer(topic, partition, &writer); !st.ok()) return st;
    std::string kind_copy(kind);
    perch_dds_Frame frame{};
    frame.key = key;
    frame.sender = sender_;
    frame.serial = serial_.fetch_add(1);
    frame.kind = kind_copy.data();
    frame.payload._buffer = reinterpret_cast<uint8_t*>(const_cast<char*>(payload.data()));
    frame.payload._length = static_cast<uint32_t>(payload.size());
    frame.payload._maximum = static_cast<uint32_t>(payload.size());
    frame.payload._release = false;
    const dds_return_t rc = dds_write(writer, &frame);
    if (rc < 0) {
      ++counters_.publish_failures;
      return Status::Unavailable(std::string("DDS write on ") + TopicName(topic) + ": " +
                                 RetcodeText(rc));
    }
    ++counters_.published;
    return Status::Ok();
  }

  Status Receive(std::vector<Message>* out, int timeout_ms) override {
    if (readers_.empty()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return Status::Ok();
    }
    dds_attach_t triggered[16];
    const dds_return_t n =
        dds_waitset_wait(waitset_, triggered, 16, DDS_MSECS(std::max(timeout_ms, 0)));
    if (n < 0) return Status::Unavailable("DDS wait: " + RetcodeText(n));
    for (const auto& r : readers_) {
      CountIncompatible(r.reader);
      for (;;) {
        void* samples[64] = {};
        dds_sample_info_t infos[64];
        const dds_return_t got = dds_take(r.reader, samples, infos, 64, 64);
        if (got <= 0) break;
        for (int i = 0; i < got; ++i) {
          const auto* f = static_cast<const perch_dds_Frame*>(samples[i]);
          Message m;
          m.topic = r.topic;
          m.key = f->key;
          m.partition = r.partition;
          if (infos[i].valid_data) {
            m.sender = f->sender;
            m.participant = ParticipantOf(r.reader, infos[i].publication_handle);
            m.kind = f->kind ? f->kind : "";
            m.payload.assign(reinterpret_cast<const char*>(f->payload._buffer), f->payload._length);
            ++counters_.received;
            out->push_back(std::move(m));
          } else if (infos[i].instance_state != DDS_IST_ALIVE) {
            m.alive = false;
            ++counters_.lost_instances;
            out->push_back(std::move(m));
          }
        }
        dds_return_loan(r.reader, samples, got);
        if (got < 64) break;
      }
    }
    return Status::Ok();
  }

  bool WaitForReader(Topic topic, const std::string& partition, int timeout_ms) override {
    dds_entity_t writer = 0;
    if (!Writer(topic, partition, &writer).ok()) return false;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
    for (;;) {
      dds_publication_matched_status_t st{};
      if (dds_get_publication_matched_status(writer, &st) == 0 && st.current_count > 0) {
        return true;
      }
      if (std::chrono::steady_clock::now() >= deadline) return false;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
  }

  BusCounters counters() const override { return counters_; }

  Status Subscribe(const Subscription& s) override {
    for (const auto& r : readers_) {
      if (r.topic == s.topic && r.partition == s.partition) return Status::Ok();
    }
    const TopicSpec& spec = kTopics[static_cast<int>(s.topic)];
    dds_entity_t topic = 0;
    {
      std::lock_guard<std::mutex> lock(mu_);
      topic = TopicEntity(s.topic);
    }
    if (topic < 0) {
      return Status::Unavailable(
          std::string("DDS reader on ") + spec.name + " (its topic): " + RetcodeText(topic) +
          SecurityHint(topic, std::string("allow subscribe on ") + spec.name +
                                  PartitionText(s.partition) + ", no rule even names the topic"));
    }
    dds_qos_t* sq = dds_create_qos();
    if (!s.partition.empty()) dds_qset_partition1(sq, s.partition.c_str());
    const dds_entity_t sub = dds_create_subscriber(participant_, sq, nullptr);
    dds_delete_qos(sq);
    if (sub < 0) return Status::Unavailable("DDS subscriber: " + RetcodeText(sub));
    dds_qos_t* rq = MakeQos(spec, false);
    const dds_entity_t reader = dds_create_reader(sub, topic, rq, nullptr);
    dds_delete_qos(rq);
    if (reader < 0) {
      dds_delete(sub);
      return Status::Unavailable(std::string("DDS reader on ") + spec.name +
                                 PartitionText(s.partition) + ": " + RetcodeText(reader) +
                                 SecurityHint(reader, std::string("allow subscribe on ") +
                                                          spec.name + PartitionText(s.partition)));
    }
    // Incompatible QoS silently does not match: count it.
    dds_set_status_mask(reader, DDS_REQUESTED_INCOMPATIBLE_QOS_STATUS);
    const dds_entity_t cond = dds_create_readcondition(reader, DDS_ANY_STATE);
    if (cond < 0 || dds_waitset_attach(waitset_, cond, reader) < 0) {
      dds_delete(sub);
      return Status::Unavailable("DDS read condition failed");
    }
    readers_.push_back({s.topic, s.partition, sub, reader, cond});
    return Status::Ok();
  }

  void Unsubscribe(const Subscription& s) override {
    for (auto it = readers_.begin(); it != readers_.end(); ++it) {
      if (it->topic == s.topic && it->partition == s.partition) {
        dds_waitset_detach(waitset_, it->cond);
        dds_delete(it->subscriber);  // and its reader and read condition
        readers_.erase(it);
        return;
      }
    }
  }

 private:
  struct ReaderEntry {
    Topic topic;
    std::string partition;
    dds_entity_t subscriber;
    dds_entity_t reader;
    dds_entity_t cond;
  };

  Status Writer(Topic topic, const std::string& partition, dds_entity_t* out) {
    std::lock_guard<std::mutex> lock(mu_);
    auto& writers = writers_[static_cast<int>(topic)];
    auto it = writers.find(partition);
    if (it != writers.end()) {
      *out = it->second;
      return Status::Ok();
    }
    const TopicSpec& spec = kTopics[static_cast<int>(topic)];
    const dds_entity_t topic_entity = TopicEntity(topic);
    if (topic_entity < 0) {
      return Status::Unavailable(
          std::string("DDS writer on ") + spec.name + " (its topic): " + RetcodeText(topic_entity) +
          SecurityHint(topic_entity, std::string("allow publish on ") + spec.name +
                                         PartitionText(partition) +
                                         ", no rule even names the topic"));
    }
    dds_qos_t* pq = dds_create_qos();
    if (!partition.empty()) dds_qset_partition1(pq, partition.c_str());
    const dds_entity_t pub = dds_create_publisher(participant_, pq, nullptr);
    dds_delete_qos(pq);
    if (pub < 0) return Status::Unavailable("DDS publisher: " + RetcodeText(pub));
    dds_qos_t* wq = MakeQos(spec, true);
    const dds_entity_t w = dds_create_writer(pub, topic_entity, wq, nullptr);
    dds_delete_qos(wq);
    if (w < 0) {
      return Status::Unavailable(
          std::string("DDS writer on ") + spec.name + ": " + RetcodeText(w) +
          SecurityHint(w, std::string("allow publish on ") + spec.name + PartitionText(partition)));
    }
    writers[partition] = w;
    *out = w;
    // With DDS Security a new writer matches readers it already knows only after the crypto
    // tokens of both endpoints were exchanged (a round trip); a volatile sample written
    // before that is lost (e.g. a worker's first results). The same holds on a plain domain
    // for a partition whose reader was created a moment ago (the coordinator's reader of
    // this worker's results). Wait for the first match, a bounded time: no reader at all
    // just means nobody listens yet.
    if ((secured_ || !partition.empty()) && !spec.transient_local) {
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
      dds_publication_matched_status_t st{};
      while ((dds_get_publication_matched_status(w, &st) != 0 || st.current_count == 0) &&
             std::chrono::steady_clock::now() < deadline) {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
      }
    }
    return Status::Ok();
  }

  // Topics are created when first used, not all at start: with DDS Security a topic can be
  // created only if a rule of the permissions names it, and each role's permissions name
  // only the topics it uses (least privilege). Returns the topic or Cyclone's error (< 0).
  // Called from Init and under mu_.
  dds_entity_t TopicEntity(Topic topic) {
    const int i = static_cast<int>(topic);
    if (topics_[i] <= 0) {
      dds_qos_t* q = MakeQos(kTopics[i], false);
      const dds_entity_t t =
          dds_create_topic(participant_, &perch_dds_Frame_desc, kTopics[i].name, q, nullptr);
      dds_delete_qos(q);
      if (t < 0) return t;
      topics_[i] = t;
    }
    return topics_[i];
  }

  // The participant of a matched writer, by the sample's publication handle (cached: the
  // lookup walks Cyclone's proxy endpoints). Called from Receive only.
  uint64_t ParticipantOf(dds_entity_t reader, dds_instance_handle_t writer) {
    if (auto it = participants_.find(writer); it != participants_.end()) return it->second;
    dds_builtintopic_endpoint_t* ep = dds_get_matched_publication_data(reader, writer);
    if (!ep) return 0;
    const uint64_t id =
        HashKey(std::string_view(reinterpret_cast<const char*>(ep->participant_key.v),
                                 sizeof(ep->participant_key.v))) |
        1;
    dds_builtintopic_free_endpoint(ep);
    if (participants_.size() > 4096) participants_.clear();  // writers of clients come and go
    participants_[writer] = id;
    return id;
  }

  void CountIncompatible(dds_entity_t reader) {
    dds_requested_incompatible_qos_status_t st{};
    if (dds_get_requested_incompatible_qos_status(reader, &st) == 0 && st.total_count_change > 0) {
      counters_.incompatible_qos += static_cast<uint64_t>(st.total_count_change);
    }
  }

  // dds_delete can hang if the interface disappeared: give it two seconds, then leave it
  // (the process is exiting anyway).
  void Shutdown() {
    const dds_entity_t domain = domain_ > 0 ? domain_ : participant_;
    if (domain <= 0) return;
    domain_ = 0;
    participant_ = 0;
    auto done = std::make_shared<std::promise<void>>();
    std::future<void> finished = done->get_future();
    std::thread([domain, done] {
      dds_delete(domain);
      done->set_value();
    }).detach();
    finished.wait_for(std::chrono::seconds(2));
  }

  uint64_t sender_ = 0;
  bool secured_ = false;  // the configuration enables DDS Security
  dds_entity_t domain_ = 0;
  dds_entity_t participant_ = 0;
  dds_entity_t waitset_ = 0;
  dds_entity_t topics_[kNumTopics] = {};
  std::vector<ReaderEntry> readers_;
  std::unordered_map<dds_instance_handle_t, uint64_t> participants_;
  std::map<std::string, dds_entity_t> writers_[kNumTopics];
  std::mutex mu_;
  std::atomic<uint32_t> serial_{0};
  BusCounters counters_;
};

}  // namespace

const char* TopicName(Topic t) { return kTopics[static_cast<int>(t)].name; }

Status Bus::PublishMessage(Topic topic, uint64_t key, const google::protobuf::MessageLite& m,
                           const std::string& partition) {
  std::string bytes;
  if (!m.SerializeToString(&bytes)) return Status::Internal("cannot serialise " + m.GetTypeName());
  return Publish(topic, key, m.GetTypeName(), bytes, partition);
}

StatusOr<std::unique_ptr<Bus>> CreateDdsBus(const BusOptions& options) {
  auto bus = std::make_unique<DdsBus>();
  if (Status st = bus->Init(options); !st.ok()) return st;
  return std::unique_ptr<Bus>(std::move(bus));
}

const char* DefaultDdsConfig() { return kDefaultDdsConfigXml; }

StatusOr<std::string> LoadDdsConfig(const std::string& path) {
  std::string file = path;
  if (file.empty()) {
    if (const char* env = std::getenv("PERCH_DDS_CONFIG"); env && *env) file = env;
  }
  if (file.empty()) return std::string(DefaultDdsConfig());
  std::ifstream in(file);
  if (!in) return Status::NotFound(file + ": cannot read the Cyclone DDS configuration");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

uint32_t ResolveDomain(int flag) {
  if (flag >= 0) return static_cast<uint32_t>(flag);
  if (const char* env = std::getenv("PERCH_DDS_DOMAIN"); env && *env) {
    return static_cast<uint32_t>(std::strtoul(env, nullptr, 10));
  }
  return 0;
}

std::string HexId(uint64_t id) {
  char buf[20];
  std::snprintf(buf, sizeof(buf), "%016llx", static_cast<unsigned long long>(id));
  return buf;
}

namespace {
std::string Partition(char kind, uint64_t id, const std::string& identity) {
  if (identity.empty()) return std::string(1, kind) + "-" + HexId(id);
  return std::string(1, kind) + "/" + identity + "/" + HexId(id);
}
}  // namespace

std::string WorkerPartition(uint64_t worker_id, const std::string& identity) {
  return Partition('w', worker_id, identity);
}

std::string ResultPartition(uint64_t worker_id, const std::string& identity) {
  return Partition('r', worker_id, identity);
}

bool ValidIdentityName(const std::string& name) {
  if (name.empty() || name.size() > 64 || !std::isalnum(static_cast<unsigned char>(name[0]))) {
    return false;
  }
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '.' && c != '_' && c != '-') {
      return false;
    }
  }
  return true;
}

uint64_t RandomId() {
  std::random_device rd;
  const uint64_t a = (static_cast<uint64_t>(rd()) << 32) ^ rd();
  const uint64_t t =
      static_cast<uint64_t>(std::chrono::high_resolution_clock::now().time_since_epoch().count());
  return (a ^ (t * 0x9e3779b97f4a7c15ull)) | 1;  // never 0
}

uint64_t HashKey(std::string_view s) { return Fnv1a64(s); }

}  // namespace perch::service
