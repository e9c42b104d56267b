// File names from scene ids: inside their folder, one to one; the output folder's lock.
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "delight/core/error.h"
#include "delight/core/file_name.h"
#include "delight/core/progress.h"

using namespace delight;

TEST(FileName, PlainIdsAreKept) {
    EXPECT_EQ(file_stem("floor"), "floor");
    EXPECT_EQ(file_stem("short_box-2.5"), "short_box-2.5");
    EXPECT_EQ(file_stem("flöör ü"), "flöör ü");  // UTF-8 and spaces are kept
}

TEST(FileName, PathsCannotEscapeTheFolder) {
    EXPECT_EQ(file_stem("../../evil"), "%2E.%2F..%2Fevil");
    EXPECT_EQ(file_stem(".."), "%2E.");
    EXPECT_EQ(file_stem("."), "%2E");
    EXPECT_EQ(file_stem(".hidden"), "%2Ehidden");
    EXPECT_EQ(file_stem("a/b\\c:d"), "a%2Fb%5Cc%3Ad");
    EXPECT_EQ(file_stem(std::string("nul\0x", 5)), "nul%00x");
    EXPECT_EQ(file_stem(""), "%");
    for (const std::string id : {"../x", "/etc/passwd", "a\\..\\b", "C:\\x", "tab\there", "new\nline"}) {
        const std::string s = file_stem(id);
        EXPECT_EQ(s.find('/'), std::string::npos) << id;
        EXPECT_EQ(s.find('\\'), std::string::npos) << id;
        EXPECT_NE(s.front(), '.') << id;
        for (char c : s) EXPECT_GE(static_cast<unsigned char>(c), 0x20) << id;
    }
}

TEST(FileName, DistinctIdsGiveDistinctStems) {
    // '%' is encoded too, so an id that looks encoded cannot meet the id it looks like.
    const std::string ids[] = {"a/b", "a%2Fb", "a_b", "a%b", "%", "", ".a", "%2Ea", "a.", "A/B"};
    std::set<std::string> stems;
    for (const auto& id : ids) EXPECT_TRUE(stems.insert(file_stem(id)).second) << id << " -> " << file_stem(id);
}

TEST(FileName, LongIdsAreCutAndHashed) {
    const std::string a(300, 'x'), b = std::string(299, 'x') + "y";
    const std::string sa = file_stem(a), sb = file_stem(b);
    EXPECT_LE(sa.size(), 180u);
    EXPECT_NE(sa, sb);
    EXPECT_EQ(sa.substr(0, 160), std::string(160, 'x'));
    std::string u;
    for (int i = 0; i < 120; ++i) u += "ü";  // 240 bytes of two-byte characters: cut between characters
    const std::string su = file_stem(u);
    EXPECT_EQ(su.substr(0, su.find('~')).size() % 2, 0u);
}

TEST(FolderLock, OneHolderAtATimeAndReleasedWithIt) {
    // recover and evaluate lock OUT while they write: a second holder is refused, in this
    // process too (a library user running two recovers into one folder), and the lock ends with
    // its holder (it was held to the end of the process, so a second call in one process failed).
    const std::string dir = ::testing::TempDir() + "delight_lock_test";
    std::filesystem::create_directories(dir);
    {
        output::FolderLock first(dir);
        try {
            output::FolderLock second(dir);
            ADD_FAILURE() << "a second lock was taken";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::Usage);
            EXPECT_NE(std::string(e.what()).find("in use by another delight run"), std::string::npos) << e.what();
        }
    }
    EXPECT_NO_THROW(output::FolderLock again(dir));
    output::FolderLock moved = output::FolderLock(dir);  // held through a move
    EXPECT_THROW(output::FolderLock other(dir), Error);
    std::filesystem::remove_all(dir);
}

namespace {
std::string slurp(const std::filesystem::path& p) {
    std::ifstream f(p);
    return std::string(std::istreambuf_iterator<char>(f), {});
}
void put(const std::filesystem::path& p, const std::string& text) {
    std::filesystem::create_directories(p.parent_path());
    std::ofstream(p) << text;
}
}  // namespace

TEST(Staging, CommitReplacesTheFilesAndRemovesWhatDescribedTheOldOnes) {
    namespace fs = std::filesystem;
    const fs::path out = fs::path(::testing::TempDir()) / "delight_staging_commit";
    fs::remove_all(out);
    put(out / "textures" / "a.exr", "old a");
    put(out / "textures" / "old_only.exr", "kept");
    put(out / "report.json", "old report");
    put(out / "evaluation.json", "old evaluation");
    put(out / output::Staging::kName / "leftover", "of a killed run");
    std::vector<std::string> moved;
    {
        output::Staging st(out.string());
        EXPECT_FALSE(fs::exists(fs::path(st.path()) / "leftover"));  // a killed run's staging is not reused
        put(fs::path(st.path()) / "textures" / "a.exr", "new a");
        put(fs::path(st.path()) / "meshes" / "m.obj", "new mesh");
        put(fs::path(st.path()) / "report.json", "new report");
        EXPECT_EQ(slurp(out / "textures" / "a.exr"), "old a");  // nothing replaced before commit
        moved = st.commit({"report.json"}, {"evaluation.json"});
    }
    EXPECT_EQ(moved, (std::vector<std::string>{"meshes/m.obj", "textures/a.exr", "report.json"}));  // report.json last
    EXPECT_EQ(slurp(out / "textures" / "a.exr"), "new a");
    EXPECT_EQ(slurp(out / "meshes" / "m.obj"), "new mesh");
    EXPECT_EQ(slurp(out / "report.json"), "new report");
    EXPECT_EQ(slurp(out / "textures" / "old_only.exr"), "kept");
    EXPECT_FALSE(fs::exists(out / "evaluation.json"));
    EXPECT_FALSE(fs::exists(out / output::Staging::kName));
    fs::remove_all(out);
}

TEST(Staging, AFailedRunLeavesTheFolderAsItWas) {
    namespace fs = std::filesystem;
    const fs::path out = fs::path(::testing::TempDir()) / "delight_staging_fail";
    fs::remove_all(out);
    put(out / "textures" / "a.exr", "old a");
    put(out / "report.json", "old report");
    {  // a run that stops before its commit
        output::Staging st(out.string());
        put(fs::path(st.path()) / "textures" / "a.exr", "new a");
    }
    EXPECT_EQ(slurp(out / "textures" / "a.exr"), "old a");
    EXPECT_FALSE(fs::exists(out / output::Staging::kName));
    // A target that cannot be replaced by a file: refused before anything moves.
    fs::create_directories(out / "textures" / "b.png");
    {
        output::Staging st(out.string());
        put(fs::path(st.path()) / "textures" / "a.exr", "new a");
        put(fs::path(st.path()) / "textures" / "b.png", "new b");
        put(fs::path(st.path()) / "report.json", "new report");
        try {
            st.commit({"report.json"});
            ADD_FAILURE() << "commit went on over a folder";
        } catch (const Error& e) {
            EXPECT_EQ(e.kind(), ErrorKind::IO);
            EXPECT_NE(std::string(e.what()).find("b.png"), std::string::npos) << e.what();
            EXPECT_NE(std::string(e.what()).find("nothing was replaced"), std::string::npos) << e.what();
        }
    }
    EXPECT_EQ(slurp(out / "textures" / "a.exr"), "old a");
    EXPECT_EQ(slurp(out / "report.json"), "old report");
    EXPECT_FALSE(fs::exists(out / output::Staging::kName));
    fs::remove_all(out);
}
