// File names from scene ids: inside their folder, one to one; the output folder's lock.
#include <filesystem>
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
