// SPDX-License-Identifier: Apache-2.0
// [tower] and [[level]]: the structure the sensors hang on (docs/config.md, conventions.md §5).
#include <string>
#include <string_view>

#include "readers.hpp"

namespace plumb::config::detail {

void read_tower(TableReader& root, Config& c, Problems& problems) {
  const toml::node* n = root.get("tower");
  if (n == nullptr || !n->is_table()) {
    problems.add(n ? line_of(*n) : 1, "tower", "missing; expected a [tower] table");
    return;
  }
  TableReader r(*n->as_table(), "tower", problems);
  r.string("id", c.tower.id, true);
  r.number("x_azimuth_deg", c.tower.x_azimuth_deg, 0.0, 360.0, true);
  r.number("height_m", c.tower.height_m, 0.0, 2000.0, true);
  // conventions.md §5, "Base segment": how the axis runs from the base up to the lowest level.
  std::string base = "fixed";
  static constexpr std::string_view kBases[] = {"fixed", "rotating"};
  r.choice("base", base, kBases);
  c.tower.base = base == "rotating" ? TowerBase::rotating : TowerBase::fixed;
  r.finish();
}

void read_level(TableReader& r, Config& c, Problems&) {
  Level l;
  locate(r, l);
  r.string("name", l.name, true);
  r.number("height_m", l.height_m, 0.0, 2000.0, true);
  c.levels.push_back(std::move(l));
}

}  // namespace plumb::config::detail
