<scene version="3.0.0">
    <include filename="inc_bsdfs.xml"/>
    <shape type="rectangle" id="included">
        <transform name="to_world"><scale value="$scale"/></transform>
        <ref id="grey"/>
    </shape>
</scene>
