// Moves captured samples from the capture thread to SQLite in batches, on its own thread.
#pragma once

#include <armcap/daemon/storage.h>

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

namespace armcap::daemon {

struct SampleWriterSettings {
  double batchInterval_s = 0.5;  ///< queued samples are committed at least this often (<= 1 s)
  int batchMaxSamples = 64;      ///< ... or as soon as this many wait
  size_t maxQueued = 30 * 600;   ///< beyond this (10 min at 30 fps) new samples are dropped
};

/// What the writer did, for the status snapshot and bench_daemon.
struct SampleWriterStats {
  uint64_t queued = 0;        ///< samples accepted by push()
  uint64_t written = 0;       ///< samples committed
  uint64_t dropped = 0;       ///< samples refused because the queue was full
  uint64_t batches = 0;       ///< transactions committed
  uint64_t failures = 0;      ///< batches SQLite refused (logged; the samples are lost)
  uint64_t fullFailures = 0;  ///< ... of them because the disk (or page limit) was full
  double maxBatch_ms = 0;     ///< slowest commit
  double totalBatch_ms = 0;   ///< sum over batches (mean = total / batches)
  size_t maxQueueDepth = 0;   ///< high-water mark of waiting samples
  std::string lastError;      ///< the last refused batch's StorageError::what()
};

/// Owns a Storage connection of its own on the writer thread. push() never waits for SQLite:
/// it appends under a mutex and returns, so the capture thread keeps its frame rate.
///
/// Threads: push(), flush(), stats() from any thread; the writer thread is internal.
class SampleWriter {
 public:
  /// Opens databasePath on the writer thread's connection; throws StorageError.
  SampleWriter(const std::string& databasePath, SampleWriterSettings settings);
  /// Commits what is queued, then stops the thread.
  ~SampleWriter();
  SampleWriter(const SampleWriter&) = delete;
  SampleWriter& operator=(const SampleWriter&) = delete;

  /// Queues one sample of a session; false if it was dropped (queue full).
  bool push(int64_t sessionId, const SampleRow& row);
  /// Blocks until everything pushed before the call is committed (end of a session).
  void flush();
  /// Live-applicable settings (SIGHUP).
  void setBatching(double batchInterval_s, int batchMaxSamples);
  SampleWriterStats stats() const;

 private:
  void run();

  Storage storage_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;     // writer: work or stop
  std::condition_variable flushed_;  // flush(): a batch was committed
  std::deque<std::pair<int64_t, SampleRow>> queue_;
  SampleWriterSettings settings_;
  SampleWriterStats stats_;
  uint64_t flushTicket_ = 0;  // pushes so far; flush() waits until committed_ reaches it
  uint64_t committed_ = 0;    // pushes handled (written, or lost to an error)
  bool flushRequested_ = false;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace armcap::daemon
