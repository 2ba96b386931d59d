// The store's part for adaptive sweeps (SCHEMA.md, adaptive_rounds): each round's requests
// as the coordinator decided them, and the stored results with their sample ranges from
// which a restarted coordinator (or a check) replays the rounds.
#include "service/store/store.h"

namespace perch::service {
namespace {

// Requests as little-endian uint32 quadruples (point, key, sample_begin, sample_end).
std::string PackRequests(const std::vector<RoundRequest>& requests) {
  std::string out(requests.size() * 16, '\0');
  unsigned char* p = reinterpret_cast<unsigned char*>(out.data());
  for (const RoundRequest& r : requests) {
    for (uint32_t v : {r.point, r.key, r.sample_begin, r.sample_end}) {
      for (int b = 0; b < 4; ++b) *p++ = static_cast<unsigned char>(v >> (8 * b));
    }
  }
  return out;
}

bool UnpackRequests(const void* data, int bytes, std::vector<RoundRequest>* out) {
  if (bytes < 0 || bytes % 16 != 0) return false;
  const unsigned char* p = static_cast<const unsigned char*>(data);
  auto next = [&p] {
    uint32_t v = 0;
    for (int b = 0; b < 4; ++b) v |= static_cast<uint32_t>(*p++) << (8 * b);
    return v;
  };
  out->clear();
  for (int i = 0; i < bytes / 16; ++i) {
    RoundRequest r;
    r.point = next();
    r.key = next();
    r.sample_begin = next();
    r.sample_end = next();
    out->push_back(r);
  }
  return true;
}

}  // namespace

Status Store::InsertRound(const std::string& sweep_id, const RoundRow& r) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(
      Prepare("INSERT INTO adaptive_rounds (sweep_id, round, points, open_points, trajectories, "
              "used_before, jobs, decided_ms, requests) VALUES (?,?,?,?,?,?,?,?,?)",
              &st));
  uint64_t trajectories = 0;
  for (const RoundRequest& q : r.requests) trajectories += q.sample_end - q.sample_begin;
  const std::string blob = PackRequests(r.requests);
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 2, r.round);
  sqlite3_bind_int64(st, 3, r.points);
  sqlite3_bind_int64(st, 4, r.open_points);
  sqlite3_bind_int64(st, 5, static_cast<int64_t>(trajectories));
  sqlite3_bind_int64(st, 6, static_cast<int64_t>(r.used_before));
  sqlite3_bind_int64(st, 7, r.jobs);
  sqlite3_bind_int64(st, 8, r.decided_ms);
  sqlite3_bind_blob(st, 9, blob.data(), static_cast<int>(blob.size()), SQLITE_TRANSIENT);
  const int rc = sqlite3_step(st);
  sqlite3_finalize(st);
  return rc == SQLITE_DONE ? Status::Ok() : Error("insert adaptive round");
}

StatusOr<std::vector<RoundRow>> Store::LoadRounds(const std::string& sweep_id) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(
      Prepare("SELECT round, points, open_points, used_before, jobs, decided_ms, requests FROM "
              "adaptive_rounds WHERE sweep_id = ? ORDER BY round",
              &st));
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  std::vector<RoundRow> rows;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    RoundRow r;
    r.round = static_cast<uint32_t>(sqlite3_column_int64(st, 0));
    r.points = static_cast<uint32_t>(sqlite3_column_int64(st, 1));
    r.open_points = static_cast<uint32_t>(sqlite3_column_int64(st, 2));
    r.used_before = static_cast<uint64_t>(sqlite3_column_int64(st, 3));
    r.jobs = static_cast<uint32_t>(sqlite3_column_int64(st, 4));
    r.decided_ms = sqlite3_column_int64(st, 5);
    if (!UnpackRequests(sqlite3_column_blob(st, 6), sqlite3_column_bytes(st, 6), &r.requests)) {
      sqlite3_finalize(st);
      return Status::Corruption(path_ + ": round " + std::to_string(r.round) + " of sweep " +
                                sweep_id + " has a malformed requests blob");
    }
    rows.push_back(std::move(r));
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("load adaptive rounds");
  return rows;
}

StatusOr<std::vector<StoredCells>> Store::LoadResultsAfter(const std::string& sweep_id,
                                                           int64_t after) {
  sqlite3_stmt* st = nullptr;
  PERCH_RETURN_IF_ERROR(Prepare(
      "SELECT r.rowid, j.sample_begin, j.sample_end, r.cells FROM results r JOIN jobs j ON "
      "j.sweep_id = r.sweep_id AND j.job_id = r.job_id WHERE r.sweep_id = ? AND r.rowid > ? "
      "ORDER BY r.rowid",
      &st));
  sqlite3_bind_text(st, 1, sweep_id.c_str(), -1, SQLITE_TRANSIENT);
  sqlite3_bind_int64(st, 2, after);
  std::vector<StoredCells> out;
  int rc = 0;
  while ((rc = sqlite3_step(st)) == SQLITE_ROW) {
    StoredCells c;
    c.row = sqlite3_column_int64(st, 0);
    c.sample_begin = static_cast<uint32_t>(sqlite3_column_int64(st, 1));
    c.sample_end = static_cast<uint32_t>(sqlite3_column_int64(st, 2));
    perch::v1::JobResult cells;
    if (!cells.ParseFromArray(sqlite3_column_blob(st, 3), sqlite3_column_bytes(st, 3))) {
      sqlite3_finalize(st);
      return Status::Corruption(path_ + ": a result of sweep " + sweep_id + " does not parse");
    }
    c.cells.assign(cells.cells().begin(), cells.cells().end());
    out.push_back(std::move(c));
  }
  sqlite3_finalize(st);
  if (rc != SQLITE_DONE) return Error("load results");
  return out;
}

}  // namespace perch::service
