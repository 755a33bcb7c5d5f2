//! The dashboard is embedded in the binary: a server started from an empty directory, without
//! `--static-dir`, serves it with the right content types and cache validators, and keeps its data
//! under that directory.

use crate::support::TempDir;

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_server_started_anywhere_serves_the_embedded_dashboard() {
    let dir = TempDir::new("anywhere");
    let server = crate::support::ServerProcess::start(&dir.0, &[]);
    let base = server.base.clone();
    let http = reqwest::Client::new();
    for (path, content_type, needle) in [
        ("/", "text/html; charset=utf-8", "<title>Clausal</title>"),
        ("/js/app.js", "text/javascript; charset=utf-8", "import"),
        ("/js/charts.js", "text/javascript; charset=utf-8", "uPlot"),
        (
            "/vendor/uplot/uPlot.esm.js",
            "text/javascript; charset=utf-8",
            "uPlot",
        ),
        (
            "/vendor/uplot/uPlot.min.css",
            "text/css; charset=utf-8",
            ".uplot",
        ),
        ("/style.css", "text/css; charset=utf-8", ":root {"),
    ] {
        let response = http.get(format!("{base}{path}")).send().await.unwrap();
        assert_eq!(response.status().as_u16(), 200, "{path}");
        let headers = response.headers().clone();
        assert_eq!(headers["content-type"], content_type, "{path}");
        assert_eq!(headers["cache-control"], "no-cache", "{path}");
        let etag = headers["etag"].to_str().unwrap().to_string();
        let body = response.text().await.unwrap();
        assert!(body.contains(needle), "{path} has {needle:?}");
        let again = http
            .get(format!("{base}{path}"))
            .header("if-none-match", &etag)
            .send()
            .await
            .unwrap();
        assert_eq!(again.status().as_u16(), 304, "{path} revalidates");
    }
    let missing = http.get(format!("{base}/nope.js")).send().await.unwrap();
    assert_eq!(missing.status().as_u16(), 404);
    drop(server);
    assert!(
        dir.0.join("data").join("clausal.db").is_file(),
        "the data dir is created under the current directory"
    );
}
