/* http_static.c — the page's files: web/ at /, uPlot's dist files at /vendor/.
 *
 * Only a path made of plain segments (letters, digits, '.', '-', '_', no segment
 * starting with '.') with a known extension is looked up, so nothing outside the two
 * directories can be named; the file is opened with O_NOFOLLOW and must be a regular
 * file. MHD has already decoded %2e%2e into "..", which the segment rule refuses. */
#include "http.h"

#include <errno.h>
#include <fcntl.h>
#include <stdio.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

/* rel is the file under dir; url, the path it was asked by (named in a 404). */
static enum MHD_Result send_file(struct MHD_Connection *c, const char *dir,
                                 const char *rel, const char *url, const char *mime)
{
    char path[4096];
    if (snprintf(path, sizeof path, "%s/%s", dir, rel) >= (int)sizeof path)
        return http_send_error(c, 404, "no such file: %.300s", url);
    int fd = open(path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0)
        return http_send_error(c, 404, "no such file: %.300s", url);
    struct stat st;
    if (fstat(fd, &st) || !S_ISREG(st.st_mode)) {
        close(fd);
        return http_send_error(c, 404, "no such file: %.300s", url);
    }
    /* MHD owns fd from here and closes it when the response is destroyed. */
    struct MHD_Response *r = MHD_create_response_from_fd((size_t)st.st_size, fd);
    if (!r) {
        close(fd);
        return MHD_NO;
    }
    MHD_add_response_header(r, "Content-Type", mime);
    /* The page is small and changes with the checkout: revalidate each load. */
    MHD_add_response_header(r, "Cache-Control", "no-cache");
    http_add_common_headers(r);
    enum MHD_Result ret = MHD_queue_response(c, 200, r);
    MHD_destroy_response(r);
    return ret;
}

enum MHD_Result http_static_serve(const http_req_t *req, const http_config_t *cfg)
{
    const char *url = req->url;
    if (!strcmp(url, "/"))
        url = "/index.html";
    /* every 404 names the path asked (an unsafe one too: it is the client's own) */
    if (!http_path_is_safe(url))
        return http_send_error(req->conn, 404, "no such file: %.300s", req->url);
    const char *mime = http_mime_for(url);
    if (!mime)
        return http_send_error(req->conn, 404, "no such file: %.300s", req->url);
    static const char vendor[] = "/vendor/";
    if (!strncmp(url, vendor, sizeof vendor - 1)) {
        const char *rel = url + sizeof vendor - 1;
        if (strchr(rel, '/') || !cfg->vendor_dir)
            return http_send_error(req->conn, 404, "no such file: %.300s", req->url);
        return send_file(req->conn, cfg->vendor_dir, rel, url, mime);
    }
    return send_file(req->conn, cfg->web_dir, url + 1, url, mime);
}
