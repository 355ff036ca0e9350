// SPDX-License-Identifier: Apache-2.0
// Test shim, loaded with LD_PRELOAD into the real plumbd: getaddrinfo(3) of a name ending in
// ".slow-dns.test" sleeps $PLUMB_SLOW_RESOLVE_MS (default 8000) and fails with EAI_AGAIN, as
// a resolver that does not answer does; every other name goes to the C library's getaddrinfo.
// Lets slow_resolve_test.cpp show that a slow broker name does not stall plumbd's main loop
// without touching the machine's resolver configuration or the network.
#include <dlfcn.h>
#include <netdb.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

namespace {

using GetaddrinfoFn = int (*)(const char*, const char*, const struct addrinfo*, struct addrinfo**);

bool slow_name(const char* node) {
  static const char kSuffix[] = ".slow-dns.test";
  if (node == nullptr) return false;
  const std::size_t n = std::strlen(node), k = sizeof kSuffix - 1;
  return n >= k && std::strcmp(node + n - k, kSuffix) == 0;
}

}  // namespace

extern "C" int getaddrinfo(const char* node, const char* service, const struct addrinfo* hints,
                           struct addrinfo** res) {
  if (slow_name(node)) {
    long ms = 8000;
    if (const char* v = std::getenv("PLUMB_SLOW_RESOLVE_MS")) ms = std::strtol(v, nullptr, 10);
    ::usleep(static_cast<useconds_t>(ms) * 1000u);
    return EAI_AGAIN;
  }
  static auto real = reinterpret_cast<GetaddrinfoFn>(dlsym(RTLD_NEXT, "getaddrinfo"));
  if (real == nullptr) return EAI_SYSTEM;
  return real(node, service, hints, res);
}
