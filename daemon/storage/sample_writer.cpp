// The batching writer thread between the capture loop and SQLite.
#include <armcap/daemon/sample_writer.h>

#include <time.h>

#include <chrono>

namespace armcap::daemon {

namespace {
double monotonicNow_s() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}
}  // namespace

SampleWriter::SampleWriter(const std::string& databasePath, SampleWriterSettings settings)
    : storage_(databasePath), settings_(settings) {
  thread_ = std::thread([this] { run(); });
}

SampleWriter::~SampleWriter() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  wake_.notify_all();
  thread_.join();
}

bool SampleWriter::push(int64_t sessionId, const SampleRow& row) {
  bool wakeWriter = false;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    if (queue_.size() >= settings_.maxQueued) {
      ++stats_.dropped;
      return false;
    }
    queue_.emplace_back(sessionId, row);
    ++stats_.queued;
    ++flushTicket_;
    if (queue_.size() > stats_.maxQueueDepth) stats_.maxQueueDepth = queue_.size();
    wakeWriter = queue_.size() >= static_cast<size_t>(settings_.batchMaxSamples);
  }
  if (wakeWriter) wake_.notify_one();
  return true;
}

void SampleWriter::flush() {
  std::unique_lock<std::mutex> lock(mutex_);
  const uint64_t ticket = flushTicket_;
  flushRequested_ = true;
  wake_.notify_one();
  flushed_.wait(lock, [&] { return committed_ >= ticket; });
}

void SampleWriter::setBatching(double batchInterval_s, int batchMaxSamples) {
  std::lock_guard<std::mutex> lock(mutex_);
  settings_.batchInterval_s = batchInterval_s;
  settings_.batchMaxSamples = batchMaxSamples;
}

SampleWriterStats SampleWriter::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

void SampleWriter::run() {
  std::unique_lock<std::mutex> lock(mutex_);
  double lastCommit_s = monotonicNow_s();
  for (;;) {
    const auto interval = std::chrono::duration<double>(settings_.batchInterval_s);
    wake_.wait_for(lock, interval, [&] {
      return stopping_ || flushRequested_ ||
             queue_.size() >= static_cast<size_t>(settings_.batchMaxSamples) ||
             (!queue_.empty() && monotonicNow_s() - lastCommit_s >= settings_.batchInterval_s);
    });
    if (queue_.empty()) {
      flushRequested_ = false;
      flushed_.notify_all();
      if (stopping_) return;
      lastCommit_s = monotonicNow_s();
      continue;
    }
    std::deque<std::pair<int64_t, SampleRow>> batch;
    batch.swap(queue_);
    flushRequested_ = false;
    lock.unlock();

    // One transaction per session present in the batch (normally exactly one).
    const double start_s = monotonicNow_s();
    std::string error;
    bool full = false;
    size_t written = 0;
    size_t begin = 0;
    while (begin < batch.size()) {
      std::vector<SampleRow> rows;
      const int64_t session = batch[begin].first;
      size_t end = begin;
      while (end < batch.size() && batch[end].first == session) rows.push_back(batch[end++].second);
      try {
        storage_.insertSamples(session, rows);
        written += rows.size();
      } catch (const StorageError& e) {
        error = e.what();
        full = full || e.full();
      }
      begin = end;
    }
    const double elapsed_ms = (monotonicNow_s() - start_s) * 1e3;

    lock.lock();
    lastCommit_s = monotonicNow_s();
    stats_.written += written;
    stats_.batches += 1;
    stats_.totalBatch_ms += elapsed_ms;
    if (elapsed_ms > stats_.maxBatch_ms) stats_.maxBatch_ms = elapsed_ms;
    if (!error.empty()) {
      stats_.failures += 1;
      if (full) stats_.fullFailures += 1;
      stats_.lastError = error;
    }
    committed_ += batch.size();
    flushed_.notify_all();
  }
}

}  // namespace armcap::daemon
