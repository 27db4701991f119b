#include <cstdint>
#include <thread>

#include <gtest/gtest.h>

#include "aldmp/executive/spsc_queue.hpp"

namespace aldmp {
namespace {

TEST(SpscQueue, FirstInFirstOutWithinItsCapacity) {
  SpscQueue<int, 4> queue;
  int value = -1;
  EXPECT_FALSE(queue.try_pop(value));
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(queue.try_push(i));
  EXPECT_FALSE(queue.try_push(4)) << "full";
  EXPECT_EQ(queue.size(), 4u);
  for (int i = 0; i < 4; ++i) {
    ASSERT_TRUE(queue.try_pop(value));
    EXPECT_EQ(value, i);
  }
  EXPECT_FALSE(queue.try_pop(value));
  // Wrapping around the ring many times.
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(queue.try_push(i));
    ASSERT_TRUE(queue.try_pop(value));
    ASSERT_EQ(value, i);
  }
}

struct Item {
  std::uint64_t index;
  std::uint64_t check;
  double payload[6];
};

TEST(SpscQueue, TwoThreadsSeeEveryItemWholeAndInOrder) {
  SpscQueue<Item, 64> queue;
  constexpr std::uint64_t kItems = 200000;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems;) {
      Item item{i, ~i, {}};
      for (int k = 0; k < 6; ++k)
        item.payload[k] = static_cast<double>(i + static_cast<std::uint64_t>(k));
      if (queue.try_push(item)) {
        ++i;
      } else {
        std::this_thread::yield();  // two cores shared with others: do not spin a time slice
      }
    }
  });
  std::uint64_t expected = 0;
  bool whole = true;
  while (expected < kItems) {
    Item item{};
    if (!queue.try_pop(item)) {
      std::this_thread::yield();
      continue;
    }
    whole = whole && item.index == expected && item.check == ~expected &&
            item.payload[5] == static_cast<double>(expected + 5);
    ++expected;
  }
  producer.join();
  EXPECT_TRUE(whole);
  EXPECT_EQ(queue.size(), 0u);
}

}  // namespace
}  // namespace aldmp
