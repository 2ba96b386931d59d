// The REST API's token file and bearer check, and the SVG id normalisation of its downloads.
#include "service/api/api_token.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include "service/api/envelope_files.h"

namespace perch::api {
namespace {

std::string TempDir() {
  std::string dir = (std::filesystem::temp_directory_path() / "perch-token-XXXXXX").string();
  EXPECT_NE(::mkdtemp(dir.data()), nullptr);
  return dir;
}

TEST(ApiToken, MadeOnceWithMode0600AndReadAgain) {
  const std::string dir = TempDir(), path = dir + "/db.sqlite.api-token";
  bool created = false;
  auto first = LoadOrCreateToken(path, &created);
  ASSERT_TRUE(first.ok()) << first.status().message();
  EXPECT_TRUE(created);
  EXPECT_EQ(first->size(), 64u);
  struct stat st {};
  ASSERT_EQ(::stat(path.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0600u);
  auto again = LoadOrCreateToken(path, &created);
  ASSERT_TRUE(again.ok());
  EXPECT_FALSE(created);
  EXPECT_EQ(*again, *first);
  // Another file, another token.
  auto other = LoadOrCreateToken(dir + "/other", &created);
  ASSERT_TRUE(other.ok());
  EXPECT_NE(*other, *first);
  std::filesystem::remove_all(dir);
}

TEST(ApiToken, RefusesAFileOthersCanRead) {
  const std::string dir = TempDir(), path = dir + "/token";
  std::ofstream(path) << "0123456789abcdef0123456789abcdef\n";
  ::chmod(path.c_str(), 0644);
  bool created = false;
  auto t = LoadOrCreateToken(path, &created);
  ASSERT_FALSE(t.ok());
  EXPECT_NE(t.status().message().find("chmod 600"), std::string::npos);
  ::chmod(path.c_str(), 0600);
  t = LoadOrCreateToken(path, &created);
  ASSERT_TRUE(t.ok());
  EXPECT_EQ(*t, "0123456789abcdef0123456789abcdef");
  std::ofstream(path) << "short\n";
  EXPECT_FALSE(LoadOrCreateToken(path, &created).ok());
  std::filesystem::remove_all(dir);
}

TEST(ApiToken, BearerMatchesOnlyTheExactToken) {
  const std::string token = "abcdef0123456789abcdef0123456789";
  EXPECT_TRUE(BearerMatches("Bearer " + token, token));
  EXPECT_FALSE(BearerMatches(token, token));
  EXPECT_FALSE(BearerMatches("Bearer " + token + "0", token));
  EXPECT_FALSE(BearerMatches("Bearer " + token.substr(1), token));
  EXPECT_FALSE(BearerMatches("Basic " + token, token));
  EXPECT_FALSE(BearerMatches("Bearer ", ""));
  std::string wrong = token;
  wrong.back() = 'x';
  EXPECT_FALSE(BearerMatches("Bearer " + wrong, token));
}

TEST(EnvelopeFiles, SvgSurfaceIdIsTheFirstSurfaces) {
  EXPECT_EQ(NormaliseSvgSurfaceId("<svg><g id=\"surface189\"><path/></g></svg>"),
            "<svg><g id=\"surface1\"><path/></g></svg>");
  // Anything else is left alone.
  EXPECT_EQ(NormaliseSvgSurfaceId("<g id=\"surface2\"></g><g id=\"surface3\"></g>"),
            "<g id=\"surface2\"></g><g id=\"surface3\"></g>");
  EXPECT_EQ(NormaliseSvgSurfaceId("<g id=\"surfacex\">"), "<g id=\"surfacex\">");
}

}  // namespace
}  // namespace perch::api
