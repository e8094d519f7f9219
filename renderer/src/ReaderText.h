// Private to the readers: the byte helpers defined in VolumeIO.cpp and the
// small text helpers that the text-header formats (NRRD, MetaImage) share.
#pragma once

#include <cctype>
#include <filesystem>
#include <string>
#include <vector>

namespace slitview {

namespace detail {  // defined in VolumeIO.cpp
// The whole file; InputError naming it when it is not a regular file (never
// blocks on a FIFO), cannot be read or is larger than the memory limit allows.
std::vector<unsigned char> readFileBytes(const std::filesystem::path& file);
// Its first n bytes (fewer when it is shorter); same checks.
std::vector<unsigned char> readFilePrefix(const std::filesystem::path& file, std::size_t n);
// InputError unless `file` is a regular file that can be opened.
void checkRegularFile(const std::filesystem::path& file);
// Inflates zlib / gzip data into at most maxOut bytes: more is an InputError,
// or, with stopAtMax, the first maxOut bytes are returned and the rest is
// never inflated (a declared size is reached).
std::vector<unsigned char> inflateBytes(const unsigned char* data, std::size_t size, const std::string& what,
                                        std::size_t maxOut, bool stopAtMax = false);
// Largest decoded byte stream a reader accepts (twice the volume memory limit, plus headers).
std::size_t maxDecodedBytes();

inline std::string trim(const std::string& s) {
  std::size_t b = 0, e = s.size();
  while (b < e && std::isspace(static_cast<unsigned char>(s[b]))) ++b;
  while (e > b && std::isspace(static_cast<unsigned char>(s[e - 1]))) --e;
  return s.substr(b, e - b);
}

inline std::string lower(std::string s) {
  for (char& c : s) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

// Whitespace-separated words.
inline std::vector<std::string> words(const std::string& s) {
  std::vector<std::string> out;
  std::size_t i = 0;
  while (i < s.size()) {
    while (i < s.size() && std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    std::size_t b = i;
    while (i < s.size() && !std::isspace(static_cast<unsigned char>(s[i]))) ++i;
    if (i > b) out.push_back(s.substr(b, i - b));
  }
  return out;
}
}  // namespace detail

}  // namespace slitview
