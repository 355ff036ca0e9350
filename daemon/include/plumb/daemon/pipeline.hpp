// SPDX-License-Identifier: Apache-2.0
// The reading pipeline: raw device reading -> axis mapping -> active calibration -> corrected
// tower-frame tilt (a storage::Sample), and per-level tilt plus top displacement (TowerValue).
//
// Signs and frames: docs/conventions.md §4-§6; the maths is model/apply.hpp and
// model/tower.hpp. The pipeline holds one precomputed ApplyPlan per sensor, so processing a
// reading allocates nothing beyond the sample's strings and never touches the disk.
#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "plumb/config/config.hpp"
#include "plumb/model/apply.hpp"
#include "plumb/model/tower.hpp"
#include "plumb/reading.hpp"
#include "plumb/result.hpp"
#include "plumb/storage/types.hpp"
#include "plumb/time.hpp"

namespace plumb::daemon {

// The calibration a sensor's corrections come from. id 0 means "none stored": the nominal
// mapping and yaw of the configuration only, with zero corrections.
struct ActiveCalibration {
  std::int64_t id = 0;
  model::SensorCalibration calibration;
};

// Converts a stored calibration (model name + named parameters) to the model's form.
// Parameter names: additive pitch_correction_deg, roll_correction_deg; mounting yaw_deg,
// offset_x_deg, offset_y_deg (docs/conventions.md §6).
Result<ActiveCalibration> from_stored(const storage::Calibration& stored);

// The model's base segment for the configured tower base (conventions.md §5).
model::BaseSegment base_segment(config::TowerBase base) noexcept;

// The model's sensor setup for a configured sensor and calibration.
model::SensorSetup sensor_setup(const config::Config& cfg, const config::Sensor& sensor,
                                const ActiveCalibration& calibration);

struct LevelTilt {
  std::string level;
  double height_m = 0.0;
  double xt_deg = 0.0;
  double yt_deg = 0.0;
  double slope_xt = 0.0;
  double slope_yt = 0.0;
  int sensors = 0;  // good sensors averaged at this level
};

struct TowerSnapshot {
  std::int64_t utc_ns = 0;
  std::vector<LevelTilt> levels;               // every configured level, bottom up
  std::vector<model::Displacement> at_levels;  // displacement at each level's height
  model::Displacement top;
  bool bracket_offset_known = false;
  model::BaseSegment base = model::BaseSegment::fixed;  // how d_1 was integrated
};

// A snapshot as storage rows of tower tower_id: one per level (1..n, bottom up) and 0 for
// the top (Pipeline::tower_rows; tower.set_reference stores the snapshot it refers to).
std::vector<storage::TowerValue> tower_rows(const std::string& tower_id, const TowerSnapshot& snap);

class Pipeline {
 public:
  // Builds one ApplyPlan per sensor; calibrations maps sensor id -> its active calibration
  // (absent: none). Fails for a sensor whose setup the model rejects.
  static Result<Pipeline> create(const config::Config& cfg,
                                 const std::map<std::string, ActiveCalibration>& calibrations);

  // One reading -> one sample. Bad readings (quality flags) are stored raw only; a reading the
  // model cannot correct (no up vector) is flagged out of range.
  storage::Sample process(const RawReading& reading);

  // Replaces a sensor's calibration (calib.apply / rollback). Fails when the sensor is unknown
  // or the model rejects the setup; the old plan is kept then.
  Status set_calibration(const std::string& sensor_id, const ActiveCalibration& calibration);
  [[nodiscard]] std::int64_t calibration_id(const std::string& sensor_id) const;
  // Corrects again a sample that process() left uncalibrated (no corrected values, or
  // calibration 0) with the sensor's calibration now, if it has one and the sample's raw
  // values are good; true when the sample changed. For samples taken while the stored
  // calibrations were unknown (storage not open yet); the tower snapshot is not touched.
  bool recorrect(storage::Sample& sample) const;
  [[nodiscard]] std::vector<std::string> sensor_ids() const;

  // Per-level tilt and top displacement from the latest good reading of every sensor no
  // older than max_age at `now` (monotonic); empty when a level has no fresh reading, since
  // a missing level cannot be integrated over.
  [[nodiscard]] std::optional<TowerSnapshot> tower(MonoTime now, Nanos max_age) const;
  // The same snapshot as storage rows: one per level (1..n, bottom up) and 0 for the top.
  [[nodiscard]] std::vector<storage::TowerValue> tower_rows(const TowerSnapshot& snap) const;

 private:
  struct SensorState {
    std::size_t config_index = 0;  // into cfg_.sensors (an index survives moves)
    model::ApplyPlan plan;
    std::int64_t calibration_id = 0;
    std::optional<model::TowerTilt> last_good;
    MonoTime last_good_at{};
    std::int64_t last_good_utc_ns = 0;
  };
  explicit Pipeline(const config::Config& cfg) : cfg_(cfg) {}

  config::Config cfg_;
  std::map<std::string, SensorState, std::less<>> sensors_;
};

}  // namespace plumb::daemon
