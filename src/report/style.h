#pragma once
// The report's style sheet (inlined into report.html: no external files).

namespace delight::report {

inline constexpr const char* kReportCss = R"css(
:root{--fg:#1d2330;--muted:#5d6472;--line:#dde1e8;--bg:#f5f6f8;--card:#fff;--accent:#2c5fa0}
*{box-sizing:border-box}
body{margin:0;background:var(--bg);color:var(--fg);font:14px/1.45 system-ui,-apple-system,"Segoe UI",Roboto,"DejaVu Sans",sans-serif}
header{background:#1f2b3d;color:#f3f5f8;padding:18px 32px 14px}
header h1{margin:0 0 4px;font-size:22px;font-weight:600}
header .sub{color:#b8c2d3;font-size:13px;word-break:break-all}
nav{background:#27364c;padding:6px 32px;position:sticky;top:0;z-index:2}
nav a{color:#dfe6f1;text-decoration:none;margin-right:18px;font-size:13px}
nav a:hover{text-decoration:underline}
main{max-width:1240px;margin:0 auto;padding:8px 24px 40px}
section.card{background:var(--card);border:1px solid var(--line);border-radius:8px;padding:14px 20px 18px;margin:18px 0}
h2{font-size:18px;margin:4px 0 10px;color:#18263b}
h3{font-size:15px;margin:14px 0 6px}
p.note,.note{color:var(--muted);font-size:12.5px;margin:4px 0 8px}
code{font:12.5px ui-monospace,"DejaVu Sans Mono",monospace;background:#eef1f5;padding:1px 4px;border-radius:3px}
table{border-collapse:collapse;font-size:13px;margin:6px 0 4px}
th,td{padding:4px 10px;border-bottom:1px solid var(--line);text-align:right;white-space:nowrap}
th{background:#f0f2f6;font-weight:600;color:#2a3346}
td.l,th.l{text-align:left}
tbody tr:nth-child(even){background:#fafbfc}
.facts{display:grid;grid-template-columns:max-content 1fr;gap:3px 16px;margin:4px 0 10px;font-size:13.5px}
.facts dt{color:var(--muted)}
.facts dd{margin:0;overflow-wrap:anywhere}
.plots{display:flex;flex-wrap:wrap;gap:18px}
.shape{border-top:1px solid var(--line);padding-top:6px;margin-top:14px}
.shape:first-of-type{border-top:none}
.maps{display:grid;grid-template-columns:repeat(auto-fill,minmax(210px,1fr));gap:14px;align-items:start}
.views{display:grid;grid-template-columns:repeat(auto-fill,minmax(200px,1fr));gap:14px;align-items:start}
.gallery{display:grid;grid-template-columns:repeat(auto-fill,minmax(200px,1fr));gap:12px;align-items:start}
figure{margin:0}
figure img{width:100%;height:auto;display:block;border:1px solid #c9ced8;background:#fff}
img.px{image-rendering:pixelated}
svg.scale{width:100%;max-width:240px;height:auto;display:block;margin-top:4px}
svg.plot{max-width:100%;height:auto}
figcaption{font-size:12px;color:var(--muted);margin-top:4px}
figcaption b{color:var(--fg)}
.missing{border:1px dashed #b9bfcb;border-radius:4px;color:var(--muted);font-size:12.5px;padding:24px 10px;text-align:center;background:#fafbfc;aspect-ratio:4/3;display:flex;align-items:center;justify-content:center}
.sw{display:inline-block;width:11px;height:11px;border:1px solid #999;vertical-align:-1px;margin-right:3px}
.legend span.item{margin-right:10px;white-space:nowrap}
.view{border-top:1px solid var(--line);padding-top:6px;margin-top:12px}
.warn{color:#8a4b00;background:#fff4e0;border:1px solid #f0d29c;border-radius:4px;padding:6px 10px;font-size:13px}
div.wide{overflow-x:auto;max-width:100%}
table.metrics th{font-weight:500;color:var(--muted);background:none}
.side{display:flex;flex-wrap:wrap;gap:28px;align-items:flex-start}
footer{color:var(--muted);font-size:12px;text-align:center;padding:10px 0 30px}
)css";

}  // namespace delight::report
