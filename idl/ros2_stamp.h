// What the bridge and the twin share on ROS 2's wire: a std_msgs/Header stamped now, in the
// field's frame (the camera's world frame, metres from the field's lower-left corner).
#pragma once

#include <chrono>
#include <cstdint>

#include "std_msgs/msg/Header.h"

namespace ddq {

inline void StampNow(std_msgs::msg::Header* h) {
  const auto ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                      std::chrono::system_clock::now().time_since_epoch())
                      .count();
  h->stamp().sec(int32_t(ns / 1000000000));
  h->stamp().nanosec(uint32_t(ns % 1000000000));
  h->frame_id("field");
}

}  // namespace ddq
