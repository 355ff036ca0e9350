// SPDX-License-Identifier: Apache-2.0
// Test helper: what is inside a PNG or SVG that plumb::plot wrote, and the check that a PNG
// is a drawn figure of the asked size. PNG: signature, IHDR
// size, the IDAT stream inflated with zlib and unfiltered (PNG spec, filter types 0-4) to
// count distinct colours. SVG: well-formed tags (every element closed, in order), the root's
// width/height/viewBox, polyline/path elements with their point counts, and the text of
// every <text> element with its character references decoded.
#pragma once

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cstdint>
#include <cstdlib>
#include <fstream>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace plumb::testing {

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

struct PngInfo {
  std::string error;  // empty when the file is a PNG we could read
  std::uint32_t width = 0;
  std::uint32_t height = 0;
  int bit_depth = 0;
  int colour_type = 0;
  std::size_t distinct_colours = 0;  // of the decoded pixels
  double non_white_fraction = 0.0;   // pixels that are not (255, 255, 255)
};

inline std::uint32_t be32(const std::string& s, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

inline PngInfo inspect_png(const std::string& path) {
  PngInfo info;
  const std::string f = slurp(path);
  if (f.size() < 33 || f.compare(0, 8, "\x89PNG\r\n\x1a\n") != 0) {
    info.error = "not a PNG signature";
    return info;
  }
  std::string idat;
  for (std::size_t at = 8; at + 12 <= f.size();) {
    const std::uint32_t len = be32(f, at);
    const std::string type = f.substr(at + 4, 4);
    if (at + 12 + len > f.size()) {
      info.error = "truncated chunk " + type;
      return info;
    }
    if (type == "IHDR") {
      info.width = be32(f, at + 8);
      info.height = be32(f, at + 12);
      info.bit_depth = static_cast<unsigned char>(f[at + 16]);
      info.colour_type = static_cast<unsigned char>(f[at + 17]);
    } else if (type == "IDAT") {
      idat += f.substr(at + 8, len);
    }
    at += 12 + len;
  }
  const int channels = info.colour_type == 6 ? 4 : info.colour_type == 2 ? 3 : 0;
  if (info.bit_depth != 8 || channels == 0) {
    info.error = "unexpected PNG format (depth " + std::to_string(info.bit_depth) + ", type " +
                 std::to_string(info.colour_type) + ")";
    return info;
  }
  const std::size_t stride = static_cast<std::size_t>(info.width) * channels;
  std::vector<unsigned char> raw((stride + 1) * info.height);
  uLongf raw_len = raw.size();
  if (uncompress(raw.data(), &raw_len, reinterpret_cast<const Bytef*>(idat.data()), idat.size()) !=
          Z_OK ||
      raw_len != raw.size()) {
    info.error = "IDAT does not inflate to height x (1 + width x channels) bytes";
    return info;
  }
  std::vector<unsigned char> prev(stride, 0), cur(stride);
  std::set<std::uint32_t> colours;
  std::size_t non_white = 0;
  for (std::uint32_t y = 0; y < info.height; ++y) {
    const unsigned char* line = raw.data() + y * (stride + 1);
    const int filter = line[0];
    for (std::size_t i = 0; i < stride; ++i) {
      const int a = i >= static_cast<std::size_t>(channels) ? cur[i - channels] : 0;
      const int b = prev[i];
      const int c = i >= static_cast<std::size_t>(channels) ? prev[i - channels] : 0;
      int pred = 0;
      switch (filter) {
        case 1:
          pred = a;
          break;
        case 2:
          pred = b;
          break;
        case 3:
          pred = (a + b) / 2;
          break;
        case 4: {
          const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
          pred = pa <= pb && pa <= pc ? a : pb <= pc ? b : c;
          break;
        }
        default:
          pred = 0;
      }
      cur[i] = static_cast<unsigned char>(line[1 + i] + pred);
    }
    for (std::size_t x = 0; x < info.width; ++x) {
      const unsigned char* px = cur.data() + x * channels;
      const std::uint32_t rgb = (static_cast<std::uint32_t>(px[0]) << 16) |
                                (static_cast<std::uint32_t>(px[1]) << 8) | px[2];
      colours.insert(rgb);
      if (rgb != 0xFFFFFFu) ++non_white;
    }
    prev.swap(cur);
  }
  info.distinct_colours = colours.size();
  info.non_white_fraction =
      static_cast<double>(non_white) / (static_cast<double>(info.width) * info.height);
  return info;
}

// A drawn figure: a PNG we can read, of width x height px, with more than 20 distinct colours
// (antialiased lines, text, legend) and more than 1 % of it not white. `info` (optional)
// gets what was read, for further checks.
inline ::testing::AssertionResult drawn_png(const std::string& path, std::uint32_t width,
                                            std::uint32_t height, PngInfo* info = nullptr) {
  const PngInfo png = inspect_png(path);
  if (info != nullptr) *info = png;
  if (!png.error.empty()) return ::testing::AssertionFailure() << path << ": " << png.error;
  if (png.width != width || png.height != height)
    return ::testing::AssertionFailure() << path << ": " << png.width << "x" << png.height
                                         << " px, expected " << width << "x" << height;
  if (png.distinct_colours <= 20)
    return ::testing::AssertionFailure()
           << path << ": only " << png.distinct_colours << " distinct colours";
  if (png.non_white_fraction <= 0.01)
    return ::testing::AssertionFailure()
           << path << ": " << png.non_white_fraction << " of it not white";
  return ::testing::AssertionSuccess();
}

struct SvgInfo {
  std::string error;  // empty when well-formed
  std::string width, height, view_box;
  int lines = 0;       // polyline and path elements
  int max_points = 0;  // the most coordinate pairs in one of them
  std::vector<std::string> texts;
};

inline std::string decode_entities(const std::string& s) {
  std::string out;
  for (std::size_t i = 0; i < s.size(); ++i) {
    if (s[i] != '&') {
      out += s[i];
      continue;
    }
    const std::size_t semi = s.find(';', i);
    if (semi == std::string::npos) {
      out += s[i];
      continue;
    }
    const std::string e = s.substr(i + 1, semi - i - 1);
    unsigned long cp = 0;
    if (!e.empty() && e[0] == '#')
      cp = e.size() > 1 && (e[1] == 'x' || e[1] == 'X') ? std::strtoul(e.c_str() + 2, nullptr, 16)
                                                        : std::strtoul(e.c_str() + 1, nullptr, 10);
    else if (e == "amp")
      cp = '&';
    else if (e == "lt")
      cp = '<';
    else if (e == "gt")
      cp = '>';
    else if (e == "quot")
      cp = '"';
    else if (e == "apos")
      cp = '\'';
    if (cp < 0x80) {
      out += static_cast<char>(cp);
    } else if (cp < 0x800) {
      out += static_cast<char>(0xC0 | (cp >> 6));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    } else {
      out += static_cast<char>(0xE0 | (cp >> 12));
      out += static_cast<char>(0x80 | ((cp >> 6) & 0x3F));
      out += static_cast<char>(0x80 | (cp & 0x3F));
    }
    i = semi;
  }
  return out;
}

inline SvgInfo inspect_svg(const std::string& path) {
  SvgInfo info;
  const std::string f = slurp(path);
  std::vector<std::string> open;
  std::string text;  // of the <text> element being read
  int in_text = 0;
  for (std::size_t i = 0; i < f.size();) {
    if (f[i] != '<') {
      const std::size_t next = f.find('<', i);
      if (in_text > 0) text += f.substr(i, next - i);
      i = next == std::string::npos ? f.size() : next;
      continue;
    }
    if (f.compare(i, 4, "<!--") == 0) {
      i = f.find("-->", i) + 3;
      continue;
    }
    const std::size_t end = f.find('>', i);
    if (end == std::string::npos) {
      info.error = "unterminated tag";
      return info;
    }
    const std::string tag = f.substr(i + 1, end - i - 1);
    i = end + 1;
    if (tag.empty() || tag[0] == '?' || tag[0] == '!') continue;
    if (tag[0] == '/') {
      const std::string name = tag.substr(1, tag.find_first_of(" \t\r\n") - 1);
      if (open.empty() || open.back() != name) {
        info.error = "</" + name + "> closes " + (open.empty() ? "nothing" : open.back());
        return info;
      }
      open.pop_back();
      if (name == "text" && --in_text == 0) info.texts.push_back(decode_entities(text));
      continue;
    }
    const std::string name = tag.substr(0, tag.find_first_of(" \t\r\n/"));
    auto attr = [&](const std::string& key) {  // key="value" after a blank
      const std::string needle = key + "=\"";
      for (std::size_t p = tag.find(needle); p != std::string::npos; p = tag.find(needle, p + 1)) {
        if (p == 0 || std::isspace(static_cast<unsigned char>(tag[p - 1])) == 0) continue;
        const std::size_t from = p + needle.size();
        return tag.substr(from, tag.find('"', from) - from);
      }
      return std::string();
    };
    if (name == "svg" && info.view_box.empty()) {
      info.width = attr("width");
      info.height = attr("height");
      info.view_box = attr("viewBox");
    }
    if (name == "polyline" || name == "path") {
      ++info.lines;
      const std::string pts = name == "polyline" ? attr("points") : attr("d");
      int pairs = 0;
      for (std::size_t k = 0; k < pts.size(); ++k)
        if (pts[k] == ',' || (name == "path" && (pts[k] == 'L' || pts[k] == 'M'))) ++pairs;
      info.max_points = std::max(info.max_points, pairs);
    }
    const bool self_closing = tag.back() == '/';
    if (!self_closing) {
      open.push_back(name);
      if (name == "text" && in_text++ == 0) text.clear();
    }
  }
  if (!open.empty()) info.error = "<" + open.back() + "> never closed";
  return info;
}

}  // namespace plumb::testing
