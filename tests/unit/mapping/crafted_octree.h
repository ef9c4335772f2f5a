#pragma once
// Hand-made OctoMap files that amplify: a few bytes standing for many nodes or cells, for the
// import's resource tests and benchmark.

#include <functional>
#include <string>

namespace semmap::test {

/// A .bt in OcTree::writeBinary's layout: from the root a chain of single inner children down
/// to depth `full_from` (the root's child 7, then child 0, so that the chain ends at the map's
/// origin), then full inner levels down to depth `last_inner`, whose nodes each have eight leaf
/// children of `leaf_bits` (0xAA: all occupied, 0x55: all free, as OctoMap reads the
/// two bits of each child). Resolution 0.05 m.
/// (7, 14, 0xAA): 2^21 nodes of 8 leaves of 8 cells, 4.8 MB for 2^27 cells; (8, 14, 0xAA): the
/// 599 KB file of exactly 2^24 cells.
inline std::string craftedBinaryTree(int full_from, int last_inner, unsigned char leaf_bits) {
  std::string data;
  std::function<void(int)> node = [&](int depth) {
    if (depth == last_inner) {
      data += static_cast<char>(leaf_bits);
      data += static_cast<char>(leaf_bits);
    } else if (depth < full_from) {
      data += depth == 0 ? std::string("\x00\xc0", 2) : std::string("\x03\x00", 2);
      node(depth + 1);
    } else {
      data += std::string("\xff\xff", 2);  // eight inner children
      for (int i = 0; i < 8; ++i) node(depth + 1);
    }
  };
  node(0);
  return "# Octomap OcTree binary file\nid OcTree\nsize 1\nres 0.05\ndata\n" + data;
}

}  // namespace semmap::test
