// The single-process side of core/cluster.h and the byte codecs that carry task results
// between ranks (the multi-rank side: scripts/mpi_test.py, CTest Mpi.*).
#include "advshield/core/cluster.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "advshield/attack/attack.h"
#include "advshield/core/parallel.h"
#include "advshield/core/types.h"

namespace advshield {
namespace {

TEST(Cluster, OneProcessIsRankZeroOfOne) {
  EXPECT_EQ(cluster::Rank(), 0);
  EXPECT_EQ(cluster::Size(), 1);
  EXPECT_TRUE(cluster::IsRoot());
  cluster::Barrier();  // no-op, must not block
  std::string bytes = "kept";
  cluster::Broadcast(bytes);
  EXPECT_EQ(bytes, "kept");
}

TEST(Cluster, DistributedForOnOneRankRunsEveryTaskOnceWithoutTheCodec) {
  std::vector<int> hits(1000, 0);
  const cluster::SlotCodec codec{[](int64_t, ByteWriter&) { FAIL() << "no slot is encoded on one rank"; },
                                 [](int64_t, ByteReader&) { FAIL() << "no slot is decoded on one rank"; }};
  cluster::DistributedFor(
      static_cast<int64_t>(hits.size()), 2,
      [&](int worker, int64_t i) {
        EXPECT_GE(worker, 0);
        EXPECT_LT(worker, 2);
        ++hits[static_cast<size_t>(i)];
      },
      codec);
  for (int h : hits) EXPECT_EQ(h, 1);
}

TEST(Bytes, ScalarsArraysAndMatricesComeBackBitForBit) {
  std::string buf;
  ByteWriter w(buf);
  w.Put<int64_t>(-7);
  w.Put(std::numeric_limits<double>::quiet_NaN());
  w.Put(-0.0);
  w.Put(true);
  const std::vector<double> v = {1.0 / 3.0, -std::numeric_limits<double>::infinity(), 5e-324};
  w.PutArray(std::span<const double>(v));
  RowMat m(2, 3);
  m << 1, 2, 3, 4, 5, 6.5;
  w.PutMatrix(m);
  RowMat empty(0, 4);
  w.PutMatrix(empty);

  ByteReader r(buf);
  EXPECT_EQ(r.Get<int64_t>(), -7);
  EXPECT_TRUE(std::isnan(r.Get<double>()));
  const double z = r.Get<double>();
  EXPECT_TRUE(z == 0.0 && std::signbit(z));
  EXPECT_TRUE(r.Get<bool>());
  std::vector<double> v2;
  r.GetArray(v2);
  ASSERT_EQ(v2.size(), v.size());
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(std::memcmp(&v[i], &v2[i], sizeof(double)), 0);
  RowMat m2;
  r.GetMatrix(m2);
  EXPECT_EQ(m2, m);
  RowMat e2(5, 5);
  r.GetMatrix(e2);
  EXPECT_EQ(e2.rows(), 0);
  EXPECT_EQ(e2.cols(), 4);
  EXPECT_TRUE(r.AtEnd());
}

TEST(Bytes, AnEvaluationRoundTripsEveryField) {
  AttackEvaluation e;
  e.k = 17;
  e.delta = {0.01, -0.02, 0.1};
  e.robustness = -std::numeric_limits<double>::infinity();
  e.unsafe = true;
  e.diverged = true;
  e.steps = 412;
  e.first_violation = 40;
  e.ret = -1234.5678901234567;
  e.interventions = 9;
  e.start_unsafe = true;
  std::string buf;
  ByteWriter w(buf);
  SaveEvaluation(e, w);
  ByteReader r(buf);
  const AttackEvaluation b = LoadEvaluation(r);
  EXPECT_TRUE(r.AtEnd());
  EXPECT_EQ(b.k, e.k);
  EXPECT_EQ(b.delta, e.delta);
  EXPECT_EQ(b.robustness, e.robustness);
  EXPECT_EQ(b.unsafe, e.unsafe);
  EXPECT_EQ(b.diverged, e.diverged);
  EXPECT_EQ(b.steps, e.steps);
  EXPECT_EQ(b.first_violation, e.first_violation);
  EXPECT_EQ(b.ret, e.ret);
  EXPECT_EQ(b.interventions, e.interventions);
  EXPECT_EQ(b.start_unsafe, e.start_unsafe);
}

TEST(BytesDeathTest, AShortBufferIsAnInternalError) {
  std::string buf;
  ByteWriter w(buf);
  w.Put<int32_t>(3);
  EXPECT_DEATH(
      {
        ByteReader r(buf);
        (void)r.Get<int64_t>();
      },
      "buffer too short");
}

}  // namespace
}  // namespace advshield
