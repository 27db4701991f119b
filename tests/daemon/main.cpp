// The daemon tests enter a private network namespace before anything else (no threads exist
// yet), so that udpm traffic of this process and of the aldmpd it starts stays on a loopback
// nobody else sees; each test process (ctest runs one per test) gets its own.
#include <cstring>

#include <gtest/gtest.h>

#include "daemon_test_util.hpp"

int main(int argc, char** argv) {
  bool listing = false;
  for (int i = 1; i < argc; ++i)
    listing = listing || std::strcmp(argv[i], "--gtest_list_tests") == 0;
  if (!listing) aldmp::test::enter_private_network();
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
