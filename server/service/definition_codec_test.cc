#include "server/service/definition_codec.h"

#include <gtest/gtest.h>

namespace a3p::server {
namespace {

TEST(DefinitionCodecTest, ADefinitionComesBackAsItWasStored) {
  TaskDefinition def;
  def.profile = core::Profile::kPaper;
  def.start = "A";
  def.resolution = 0.5;
  def.drift = core::DriftMode::kDetect;
  def.states = {{"A", {"x", "y"}, false}, {"B", {}, true}};
  const StatusOr<TaskDefinition> back = DecodeStoredDefinition(EncodeStoredDefinition(def));
  ASSERT_TRUE(back.ok()) << back.status().ToString();
  EXPECT_EQ(back->profile, core::Profile::kPaper);
  EXPECT_EQ(back->start, "A");
  EXPECT_EQ(back->resolution, 0.5);
  EXPECT_EQ(back->drift, core::DriftMode::kDetect);
  ASSERT_EQ(back->states.size(), 2u);
  EXPECT_EQ(back->states[0].approaches, (std::vector<std::string>{"x", "y"}));
  EXPECT_TRUE(back->states[1].terminal);
}

TEST(DefinitionCodecTest, WhatAnOlderDaemonStoredIsRead) {
  // Written by a3pd 0.1 (the keys in the order its request parser kept them, no "states").
  const StatusOr<TaskDefinition> old =
      DecodeStoredDefinition(R"({"profile":"robust","drift":"adapt","start":"S"})");
  ASSERT_TRUE(old.ok());
  EXPECT_EQ(old->profile, core::Profile::kRobust);
  EXPECT_EQ(old->start, "S");
  EXPECT_TRUE(old->states.empty());
}

TEST(DefinitionCodecTest, AnUnreadableDefinitionIsDataLoss) {
  for (const char* text : {"", "not json", "[]", R"({"profile":"fast"})", R"({"states":[{}]})",
                           R"({"states":[{"state":"A","approaches":[1]}]})"}) {
    EXPECT_EQ(DecodeStoredDefinition(text).status().code(), StatusCode::kDataLoss) << text;
  }
}

}  // namespace
}  // namespace a3p::server
