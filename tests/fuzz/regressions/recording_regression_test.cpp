// Regressions of the recording reader (hal/replay) found by fuzz_recording.
#include <armcap/hal/recording.h>

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <string>

namespace {

using armcap::hal::ErrorCode;

std::string writeTemp(const std::string& name, const std::string& text) {
  const std::filesystem::path path = std::filesystem::temp_directory_path() /
                                     ("armcap-" + std::to_string(::getpid()) + "-" + name);
  std::ofstream(path) << text;
  return path.string();
}

// fuzz_recording, corpus/recording/crash-subject-json-number-overflow: subject.json holding
// `4488e902 "ma}` made nlohmann::json throw out_of_range 406 (number overflow), not the
// parse_error loadJson caught, and std::terminate ended the replay (armcap process).
TEST(RecordingRegression, JsonNumberOverflowIsOneLineError) {
  for (const char* text : {"4488e902 \"ma}\n", "{\"mass_kg\": 1e400}\n"}) {
    SCOPED_TRACE(text);
    const std::string path = writeTemp("subject.json", text);
    const auto subject = armcap::hal::readSubjectJson(path);
    ASSERT_FALSE(subject.isOk());
    EXPECT_EQ(subject.status().code(), ErrorCode::InvalidArgument);
    EXPECT_EQ(subject.status().message().rfind(path + ": not valid JSON", 0), 0u)
        << subject.status().message();
    EXPECT_EQ(subject.status().message().find('\n'), std::string::npos);
    const auto camera = armcap::hal::readCameraJson(path);  // same loader
    ASSERT_FALSE(camera.isOk());
    EXPECT_EQ(camera.status().code(), ErrorCode::InvalidArgument);
    std::filesystem::remove(path);
  }
}

}  // namespace
