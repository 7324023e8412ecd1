// The "none" GPIO backend, for boxes without a button or LEDs.
#include <armcap/hal/gpio.h>

#include "backends.h"

namespace armcap::hal {

namespace {

/// No GPIO: no button (eventFd() = -1), LED levels only remembered (visible in status).
class GpioNone final : public Gpio {
 public:
  Status open() override {
    open_ = true;
    return Status::ok();
  }
  void close() override {
    open_ = false;
    levels_ = {};
  }
  int eventFd() const override { return -1; }
  Status readEvents(GpioEvents&) override {
    return open_ ? Status::ok() : Status{ErrorCode::InvalidState, "gpio none: not open"};
  }
  Status setLeds(const LedLevels& levels) override {
    if (!open_) return {ErrorCode::InvalidState, "gpio none: not open"};
    levels_ = levels;
    return Status::ok();
  }
  LedLevels leds() const override { return levels_; }
  std::string describe() const override { return "none (no button, no LEDs)"; }

 private:
  bool open_ = false;
  LedLevels levels_{};
};

}  // namespace

namespace detail {
std::unique_ptr<Gpio> makeGpioNone() { return std::make_unique<GpioNone>(); }
}  // namespace detail

}  // namespace armcap::hal
