<scene version="3.0.0">
    <path value="assets"/>
    <default name="scale" value="2"/>
    <include filename="fragments/inc_shapes.xml"/>
    <shape type="obj" id="after">
        <string name="filename" value="quad_pentagon.obj"/>
        <ref id="grey"/>
    </shape>
</scene>
