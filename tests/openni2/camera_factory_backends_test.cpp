// The camera factory's openni2 and freenect cases: an .oni path given as a replay is played
// by the openni2 backend (`armcap process FILE.oni`), and "freenect" builds CameraFreenect.
#include <armcap/daemon/camera_factory.h>
#include <armcap/hal/camera_freenect.h>

#include <gtest/gtest.h>

namespace armcap::daemon {
namespace {

TEST(CameraFactoryBackends, OniPathAsReplayIsPlayedByOpenNI2) {
  CameraSettings settings;
  settings.backend = "replay";
  settings.replay.path = "/nonexistent/session.ONI";
  auto camera = makeCamera(settings);
  ASSERT_TRUE(camera) << camera.status().message();
  const hal::Status s = camera.value()->open();
  EXPECT_EQ(s.code(), hal::ErrorCode::NotFound);
  // The openni2 backend's words, not the replay backend's.
  EXPECT_EQ(s.message(), "OpenNI2 recording /nonexistent/session.ONI does not exist");
}

TEST(CameraFactoryBackends, FreenectIsBuiltAndSaysWhenNoKinectIsPlugged) {
  bool listed = false;
  for (const CameraBackendEntry& e : cameraBackends())
    if (e.name == "freenect") listed = e.built;
  EXPECT_TRUE(listed);
  auto kinects = hal::listFreenectDevices();
  if (kinects && !kinects->empty()) GTEST_SKIP() << "a Kinect is plugged in";
  CameraSettings settings;
  settings.backend = "freenect";
  auto camera = makeCamera(settings);
  ASSERT_TRUE(camera) << camera.status().message();
  const hal::Status s = camera.value()->open();
  EXPECT_EQ(s.code(), hal::ErrorCode::NotFound);
  EXPECT_EQ(s.message(), "no Kinect for Xbox 360 found (libfreenect sees 0 devices)");
}

}  // namespace
}  // namespace armcap::daemon
