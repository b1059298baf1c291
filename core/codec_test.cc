#include "core/codec.h"

#include <gtest/gtest.h>

#include "core/model_codec.h"
#include "core/policy.h"

namespace a3p::core {
namespace {

Table Learned(Profile p) {
  Table t(p);
  std::uint64_t x = 0x9e3779b97f4a7c15ULL;
  for (int i = 0; i < 5000; ++i) {
    x ^= x << 13, x ^= x >> 7, x ^= x << 17;
    const double u = static_cast<double>(x >> 11) * 0x1.0p-53;
    const bool tail = (x & 31) == 0;
    t.Apply({(x & 64) ? "NAV" : "START", (x & 128) ? "auto" : "tele",
             (tail ? 240.0 : 60.0) + 8.0 * u,
             (x & 64) ? std::nullopt : std::optional<std::string>("NAV"), (x & 64) != 0});
  }
  return t;
}

TEST(CodecTest, DecodeOfEncodeIsBitIdentical) {
  for (Profile p : {Profile::kPaper, Profile::kRobust}) {
    const Table t = Learned(p);
    const StatusOr<Table> back = DecodeTable(EncodeTable(t));
    ASSERT_TRUE(back.ok()) << back.status().ToString();
    EXPECT_TRUE(back->Equals(t));
    EXPECT_EQ(EncodeTable(*back), EncodeTable(t));
  }
}

TEST(CodecTest, DecodedTableLearnsOnExactlyLikeTheOriginal) {
  Table a = Learned(Profile::kRobust);
  Table b = *DecodeTable(EncodeTable(a));
  for (int i = 0; i < 1000; ++i) {
    const Outcome o{"NAV", "auto", 60.0 + 0.01 * i, std::nullopt, true};
    a.Apply(o);
    b.Apply(o);
  }
  EXPECT_TRUE(a.Equals(b));
}

TEST(CodecTest, TruncatedOrCorruptSnapshotsAreRejected) {
  const std::string bytes = EncodeTable(Learned(Profile::kRobust));
  for (std::size_t n = 0; n < bytes.size(); n += 7) {
    EXPECT_FALSE(DecodeTable(std::string_view(bytes).substr(0, n)).ok()) << n;
  }
  std::string bad = bytes;
  bad[0] ^= 1;
  EXPECT_EQ(DecodeTable(bad).status().code(), StatusCode::kDataLoss);
  EXPECT_FALSE(DecodeTable(bytes + "x").ok());
}

// A task model travels with a history point whose policies are still to be searched.
TEST(CodecTest, TaskModelsRoundTripBitForBitAndTruncationsAreRejected) {
  const TaskModel m = ModelFromTable(Learned(Profile::kRobust)).value();
  std::string bytes;
  ByteWriter w(&bytes);
  EncodeTaskModel(m, w);
  TaskModel back;
  ByteReader r(bytes);
  ASSERT_TRUE(DecodeTaskModel(r, &back));
  EXPECT_TRUE(r.done());
  std::string again;
  ByteWriter w2(&again);
  EncodeTaskModel(back, w2);
  EXPECT_EQ(again, bytes);
  EXPECT_EQ(BestPolicy(back, back.start, 0.1).figures.cvar,
            BestPolicy(m, m.start, 0.1).figures.cvar);
  for (std::size_t n = 0; n + 1 < bytes.size(); n += 5) {
    ByteReader cut(std::string_view(bytes).substr(0, n));
    TaskModel partial;
    EXPECT_FALSE(DecodeTaskModel(cut, &partial) && cut.done()) << n;
  }
}

}  // namespace
}  // namespace a3p::core
