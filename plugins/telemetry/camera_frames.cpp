// telemetry.camera_frames: a star camera's frame list on its own (star_camera.csv and the
// frames it names), for images without the rest of a flight folder: a night-sky test of the
// camera, or frames from another payload. The frames' times stay receiver times.

#include "larmor/flight/star_camera.hpp"
#include "larmor/sdk.hpp"
#include "readers.hpp"

namespace larmor::telemetry {

namespace fs = std::filesystem;

class CameraFrameList final : public Stage {
 public:
  Output<CameraFrames> frames{this, "frames",
                              "star_camera.csv: frame, t_rx_s, file, exposure_s (+ fov_deg and "
                              "the file's other columns), flag; metadata folder"};

  Param<Path> path{this,
                   {.name = "path",
                    .doc = "star_camera.csv (plugins/starsensor/README.md, \"Star camera: "
                           "formats\"); each row's file is relative to its folder unless "
                           "absolute"}};

  void run(StageContext& context) override {
    const fs::path file = path().value;
    if (!fs::is_regular_file(file))
      throw DataError(
          fmt::format("{}: no such file (expected star_camera.csv: frame, t_rx_s, "
                      "file, exposure_s)",
                      file.string()));
    context.record_input_file(file);
    frames.put(read_camera_frames(file, file.parent_path(), context));
  }
};

}  // namespace larmor::telemetry

LARMOR_STAGE(larmor::telemetry::CameraFrameList,
             "telemetry.camera_frames",
             "A star camera's frame list (star_camera.csv) on its own, without a flight folder");
