// The OBJ that recover writes for each shape (its mesh with the atlas uvs).
#include <gtest/gtest.h>

#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "delight/atlas/atlas.h"
#include "delight/core/random.h"
#include "delight/export/obj.h"
#include "delight/scene/scene.h"

using namespace delight;

TEST(ExportObj, EveryFloatReadsBackExactlyAcrossChunks) {
    // More lines than one formatting chunk (2^16) of each kind, with floats that need all nine
    // digits: every position, uv (written as 1 − v) and normal must read back as the very same
    // float, every face as written, in order, whichever chunk its line fell in.
    const uint32_t nv = 70000;
    scene::Mesh mesh;
    mesh.id = "cloud";
    atlas::Atlas at;
    at.size = 512;
    at.chart_count = 1;
    Pcg32 rng(7);
    for (uint32_t i = 0; i < nv; ++i) {
        mesh.positions.push_back({rng.next_float() * 3.0f - 1.5f, rng.next_float() * 1e-3f, 1e4f * rng.next_float()});
        Vec3f n{rng.next_float() - 0.5f, rng.next_float() - 0.5f, rng.next_float() + 0.1f};
        mesh.normals.push_back(n / length(n));
        at.uvs.push_back({rng.next_float(), rng.next_float()});
        at.xref.push_back(nv - 1 - i);  // new vertex i is the mesh's vertex nv − 1 − i
    }
    for (uint32_t i = 0; i + 2 < nv; ++i) at.triangles.push_back({i, i + 1, i + 2});
    const std::string path = ::testing::TempDir() + "export_cloud.obj";
    exporter::write_obj(path, mesh, at);

    std::ifstream f(path);
    ASSERT_TRUE(f.good());
    std::string line;
    std::size_t v = 0, vt = 0, vn = 0, faces = 0;
    while (std::getline(f, line)) {
        if (line.empty() || line[0] == '#') continue;
        std::istringstream in(line);
        std::string tag;
        in >> tag;
        std::string a, b, c;
        in >> a >> b >> c;
        auto num = [](const std::string& s) { return std::strtof(s.c_str(), nullptr); };
        if (tag == "v") {
            ASSERT_LT(v, nv);
            const Vec3f& p = mesh.positions[at.xref[v]];
            ASSERT_EQ(num(a), p.x) << "v line " << v;
            ASSERT_EQ(num(b), p.y) << "v line " << v;
            ASSERT_EQ(num(c), p.z) << "v line " << v;
            ++v;
        } else if (tag == "vt") {
            ASSERT_LT(vt, nv);
            ASSERT_EQ(num(a), at.uvs[vt].x) << "vt line " << vt;
            ASSERT_EQ(num(b), 1.0f - at.uvs[vt].y) << "vt line " << vt;
            ++vt;
        } else if (tag == "vn") {
            ASSERT_LT(vn, nv);
            const Vec3f& n = mesh.normals[at.xref[vn]];
            ASSERT_EQ(num(a), n.x) << "vn line " << vn;
            ASSERT_EQ(num(b), n.y) << "vn line " << vn;
            ASSERT_EQ(num(c), n.z) << "vn line " << vn;
            ++vn;
        } else if (tag == "f") {
            ASSERT_LT(faces, at.triangles.size());
            const auto& t = at.triangles[faces];
            const std::string want[3] = {std::to_string(t[0] + 1), std::to_string(t[1] + 1), std::to_string(t[2] + 1)};
            EXPECT_EQ(a, want[0] + "/" + want[0] + "/" + want[0]) << "face " << faces;
            EXPECT_EQ(c, want[2] + "/" + want[2] + "/" + want[2]) << "face " << faces;
            ++faces;
        } else {
            FAIL() << "unexpected line: " << line;
        }
    }
    EXPECT_EQ(v, nv);
    EXPECT_EQ(vt, nv);
    EXPECT_EQ(vn, nv);
    EXPECT_EQ(faces, at.triangles.size());
    std::remove(path.c_str());
}
