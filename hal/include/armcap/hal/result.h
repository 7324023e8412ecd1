// Errors as values for the HAL: a Status with a message a person can act on, and Result<T>.
#pragma once

#include <optional>
#include <string>
#include <utility>

namespace armcap::hal {

/// What went wrong, coarse enough for a caller to decide what to do next.
enum class ErrorCode {
  Ok = 0,
  NotFound,          ///< no device / file does not exist
  InvalidArgument,   ///< bad configuration value or malformed input
  Unsupported,       ///< mode or feature the device does not offer
  Busy,              ///< device used by another process
  PermissionDenied,  ///< e.g. USB device not accessible (udev rule missing)
  DeviceLost,        ///< device vanished while in use
  EndOfStream,       ///< a finite source (recording) has no more frames
  Timeout,           ///< no frame within the requested time
  InvalidState,      ///< call not allowed in the current lifecycle state
  IoError,           ///< read/write failure
};

/// Success, or an error code and one line of explanation ("file rgb/0001.png listed in
/// rgb.txt:12 does not exist").
class Status {
 public:
  Status() = default;
  Status(ErrorCode code, std::string message) : code_(code), message_(std::move(message)) {}
  static Status ok() { return {}; }

  bool isOk() const { return code_ == ErrorCode::Ok; }
  explicit operator bool() const { return isOk(); }
  ErrorCode code() const { return code_; }
  const std::string& message() const { return message_; }

 private:
  ErrorCode code_ = ErrorCode::Ok;
  std::string message_;
};

/// A value or the Status explaining why there is none.
template <typename T>
class Result {
 public:
  Result(T value) : value_(std::move(value)) {}
  Result(Status error) : status_(std::move(error)) {}

  bool isOk() const { return value_.has_value(); }
  explicit operator bool() const { return isOk(); }
  const Status& status() const { return status_; }
  T& value() { return *value_; }
  const T& value() const { return *value_; }
  T* operator->() { return &*value_; }
  const T* operator->() const { return &*value_; }
  T& operator*() { return *value_; }

 private:
  std::optional<T> value_;
  Status status_;
};

}  // namespace armcap::hal
