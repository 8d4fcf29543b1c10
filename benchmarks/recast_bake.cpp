// benchmarks/recast_bake.cpp: times Recast's solo-mesh bake (RecastDemo Sample_SoloMesh::handleBuild, Detour
// data included) of a y-up OBJ with the settings given on the command line.  Built against Recast
// fetched into a scratch folder outside this repository (see benchmarks/_navmesh_paths.py); Recast
// itself is never vendored here.
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <cmath>
#include <vector>
#include <string>
#include <chrono>
#include <algorithm>
#include "Recast.h"
#include "DetourNavMeshBuilder.h"
#include "DetourNavMesh.h"
#include "DetourAlloc.h"

static bool loadObj(const char* path, std::vector<float>& v, std::vector<int>& t) {
    FILE* f = fopen(path, "r"); if (!f) return false;
    char line[4096];
    while (fgets(line, sizeof line, f)) {
        if (line[0] == 'v' && line[1] == ' ') { float x, y, z; sscanf(line + 2, "%f %f %f", &x, &y, &z); v.push_back(x); v.push_back(y); v.push_back(z); }
        else if (line[0] == 'f' && line[1] == ' ') {
            std::vector<int> idx; char* p = line + 2;
            while (*p) { while (*p == ' ' || *p == '\t') p++; if (!*p || *p == '\n' || *p == '\r') break;
                int i = atoi(p); if (i < 0) i = (int)(v.size() / 3) + i + 1; idx.push_back(i - 1);
                while (*p && *p != ' ' && *p != '\t' && *p != '\n') p++; }
            for (size_t k = 2; k < idx.size(); k++) { t.push_back(idx[0]); t.push_back(idx[k - 1]); t.push_back(idx[k]); }
        }
    }
    fclose(f); return true;
}

int main(int argc, char** argv) {
    if (argc < 10) { fprintf(stderr, "usage: bake mesh.obj cs ch agentHeight agentRadius agentClimb slopeDeg regionMinArea_m2 repeats\n"); return 2; }
    std::vector<float> verts; std::vector<int> tris;
    if (!loadObj(argv[1], verts, tris)) { fprintf(stderr, "cannot read %s\n", argv[1]); return 1; }
    float cs = atof(argv[2]), ch = atof(argv[3]), ah = atof(argv[4]), ar = atof(argv[5]), ac = atof(argv[6]), slope = atof(argv[7]), area = atof(argv[8]);
    int repeats = atoi(argv[9]);
    int nv = (int)verts.size() / 3, nt = (int)tris.size() / 3;
    rcConfig cfg; memset(&cfg, 0, sizeof cfg);
    cfg.cs = cs; cfg.ch = ch; cfg.walkableSlopeAngle = slope;
    cfg.walkableHeight = (int)ceilf(ah / ch); cfg.walkableClimb = (int)floorf(ac / ch); cfg.walkableRadius = (int)ceilf(ar / cs);
    cfg.maxEdgeLen = (int)(12.0f / cs); cfg.maxSimplificationError = 1.3f;
    cfg.minRegionArea = (int)ceilf(area / (cs * cs)); cfg.mergeRegionArea = 400;  // RecastDemo: regionMergeSize 20 -> 20^2 cells
    cfg.maxVertsPerPoly = 6; cfg.detailSampleDist = 6.0f * cs; cfg.detailSampleMaxError = 1.0f * ch;
    rcCalcBounds(verts.data(), nv, cfg.bmin, cfg.bmax);
    rcCalcGridSize(cfg.bmin, cfg.bmax, cfg.cs, &cfg.width, &cfg.height);
    std::vector<double> times; int polys = 0, spans = 0;
    for (int r = 0; r < repeats; r++) {
        rcContext ctx(false);
        auto t0 = std::chrono::steady_clock::now();
        rcHeightfield* solid = rcAllocHeightfield();
        rcCreateHeightfield(&ctx, *solid, cfg.width, cfg.height, cfg.bmin, cfg.bmax, cfg.cs, cfg.ch);
        std::vector<unsigned char> areas(nt, 0);
        rcMarkWalkableTriangles(&ctx, cfg.walkableSlopeAngle, verts.data(), nv, tris.data(), nt, areas.data());
        rcRasterizeTriangles(&ctx, verts.data(), nv, tris.data(), areas.data(), nt, *solid, cfg.walkableClimb);
        rcFilterLowHangingWalkableObstacles(&ctx, cfg.walkableClimb, *solid);
        rcFilterLedgeSpans(&ctx, cfg.walkableHeight, cfg.walkableClimb, *solid);
        rcFilterWalkableLowHeightSpans(&ctx, cfg.walkableHeight, *solid);
        rcCompactHeightfield* chf = rcAllocCompactHeightfield();
        rcBuildCompactHeightfield(&ctx, cfg.walkableHeight, cfg.walkableClimb, *solid, *chf);
        rcFreeHeightField(solid);
        rcErodeWalkableArea(&ctx, cfg.walkableRadius, *chf);
        rcBuildDistanceField(&ctx, *chf);
        rcBuildRegions(&ctx, *chf, 0, cfg.minRegionArea, cfg.mergeRegionArea);
        rcContourSet* cset = rcAllocContourSet();
        rcBuildContours(&ctx, *chf, cfg.maxSimplificationError, cfg.maxEdgeLen, *cset);
        rcPolyMesh* pmesh = rcAllocPolyMesh();
        rcBuildPolyMesh(&ctx, *cset, cfg.maxVertsPerPoly, *pmesh);
        rcPolyMeshDetail* dmesh = rcAllocPolyMeshDetail();
        rcBuildPolyMeshDetail(&ctx, *pmesh, *chf, cfg.detailSampleDist, cfg.detailSampleMaxError, *dmesh);
        spans = chf->spanCount;
        rcFreeCompactHeightfield(chf); rcFreeContourSet(cset);
        for (int i = 0; i < pmesh->npolys; ++i) pmesh->flags[i] = 1;
        dtNavMeshCreateParams params; memset(&params, 0, sizeof params);
        params.verts = pmesh->verts; params.vertCount = pmesh->nverts; params.polys = pmesh->polys;
        params.polyAreas = pmesh->areas; params.polyFlags = pmesh->flags; params.polyCount = pmesh->npolys; params.nvp = pmesh->nvp;
        params.detailMeshes = dmesh->meshes; params.detailVerts = dmesh->verts; params.detailVertsCount = dmesh->nverts;
        params.detailTris = dmesh->tris; params.detailTriCount = dmesh->ntris;
        params.walkableHeight = ah; params.walkableRadius = ar; params.walkableClimb = ac;
        rcVcopy(params.bmin, pmesh->bmin); rcVcopy(params.bmax, pmesh->bmax);
        params.cs = cfg.cs; params.ch = cfg.ch; params.buildBvTree = true;
        unsigned char* navData = 0; int navDataSize = 0;
        bool ok = dtCreateNavMeshData(&params, &navData, &navDataSize);
        auto t1 = std::chrono::steady_clock::now();
        polys = pmesh->npolys;
        if (ok) dtFree(navData);
        rcFreePolyMesh(pmesh); rcFreePolyMeshDetail(dmesh);
        times.push_back(std::chrono::duration<double>(t1 - t0).count());
    }
    std::sort(times.begin(), times.end());
    printf("{\"triangles\": %d, \"grid\": [%d, %d], \"spans\": %d, \"polys\": %d, \"median_s\": %.6f, \"min_s\": %.6f}\n",
           nt, cfg.width, cfg.height, spans, polys, times[times.size() / 2], times[0]);
    return 0;
}
