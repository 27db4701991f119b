// The LCM URL a program opens, and the cause named when LCM cannot open it.
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "aldmp/executive/lcm_url.hpp"

namespace aldmp::test {
namespace {

TEST(LcmUrl, TheEffectiveUrlIsTheGivenOneElseTheEnvironmentsElseLcmsDefault) {
  const char* saved = std::getenv("LCM_DEFAULT_URL");
  const std::string kept = saved != nullptr ? saved : "";
  unsetenv("LCM_DEFAULT_URL");
  EXPECT_EQ(effective_lcm_url(""), "udpm://239.255.76.67:7667?ttl=0");
  EXPECT_EQ(effective_lcm_url("memq://"), "memq://");
  setenv("LCM_DEFAULT_URL", "tcpq://127.0.0.1:7700", 1);
  EXPECT_EQ(effective_lcm_url(""), "tcpq://127.0.0.1:7700");
  EXPECT_EQ(effective_lcm_url("memq://"), "memq://");
  if (saved != nullptr) {
    setenv("LCM_DEFAULT_URL", kept.c_str(), 1);
  } else {
    unsetenv("LCM_DEFAULT_URL");
  }
}

TEST(LcmUrl, AFailureNamesTheCause) {
  // Port 1 on loopback: nothing listens there.
  const std::string tcpq = lcm_open_failure("tcpq://127.0.0.1:1");
  EXPECT_EQ(tcpq.rfind("cannot open LCM at 'tcpq://127.0.0.1:1': connecting to 127.0.0.1:1: "
                       "Connection refused (tcpq needs LCM's TCP service listening there",
                       0),
            0u)
      << tcpq;
  EXPECT_NE(tcpq.find("lcm.lcm.TCPService 1;"), std::string::npos) << tcpq;
  EXPECT_NE(lcm_open_failure("tcpq://no-such-host.invalid:7700")
                .find("cannot resolve 'no-such-host.invalid'"),
            std::string::npos);
  EXPECT_NE(
      lcm_open_failure("udpm://239.255.76.67:7667?ttl=0").find("udpm needs a multicast route"),
      std::string::npos);
  EXPECT_EQ(lcm_open_failure("bogus://x"), "cannot open LCM at 'bogus://x'");
}

}  // namespace
}  // namespace aldmp::test
